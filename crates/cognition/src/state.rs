//! Working memory: the state, a `u16` read off the salience map.

use crate::SALIENCE_CELLS;

/// One of the five fovea regions, on the 16×16 grid (and the 4×4 state grid).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Region {
    /// Quadrant 0: rows 0–7, columns 0–7 (state cells 0, 1, 4, 5).
    TopLeft = 0,
    /// Quadrant 1: rows 0–7, columns 8–15 (state cells 2, 3, 6, 7).
    TopRight = 1,
    /// Quadrant 2: rows 8–15, columns 0–7 (state cells 8, 9, 12, 13).
    BottomLeft = 2,
    /// Quadrant 3: rows 8–15, columns 8–15 (state cells 10, 11, 14, 15).
    BottomRight = 3,
    /// The centre: rows 4–11, columns 4–11 (state cells 5, 6, 9, 10).
    Centre = 4,
}

impl Region {
    /// The five regions by index.
    pub const ALL: [Region; 5] = [
        Region::TopLeft,
        Region::TopRight,
        Region::BottomLeft,
        Region::BottomRight,
        Region::Centre,
    ];

    /// Whether a cell of the 16×16 salience grid lies in the region.
    pub fn contains(self, cell: usize) -> bool {
        let (row, col) = (cell / 16, cell % 16);
        match self {
            Region::TopLeft => row < 8 && col < 8,
            Region::TopRight => row < 8 && col >= 8,
            Region::BottomLeft => row >= 8 && col < 8,
            Region::BottomRight => row >= 8 && col >= 8,
            Region::Centre => (4..12).contains(&row) && (4..12).contains(&col),
        }
    }

    /// The cells of the 4×4 state grid that the region covers.
    pub fn state_cells(self) -> [usize; 4] {
        match self {
            Region::TopLeft => [0, 1, 4, 5],
            Region::TopRight => [2, 3, 6, 7],
            Region::BottomLeft => [8, 9, 12, 13],
            Region::BottomRight => [10, 11, 14, 15],
            Region::Centre => [5, 6, 9, 10],
        }
    }

    /// The quadrant that holds a 16×16 cell.
    pub fn quadrant_of(cell: usize) -> Region {
        let (row, col) = (cell / 16, cell % 16);
        match (row >= 8, col >= 8) {
            (false, false) => Region::TopLeft,
            (false, true) => Region::TopRight,
            (true, false) => Region::BottomLeft,
            (true, true) => Region::BottomRight,
        }
    }
}

/// Encodes the state: max-pool L with a 4×4 kernel and stride 4, min-max normalise
/// the 4×4 grid and set bit `row * 4 + col` where the value exceeds 0.5. A flat grid
/// (max = min) is state 0.
pub fn encode(salience: &[f32; SALIENCE_CELLS]) -> u16 {
    let mut pooled = [f32::NEG_INFINITY; 16];
    for (cell, &v) in salience.iter().enumerate() {
        let (row, col) = (cell / 16, cell % 16);
        let k = (row / 4) * 4 + col / 4;
        pooled[k] = pooled[k].max(v);
    }
    let (lo, hi) = pooled
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return 0;
    }
    pooled.iter().enumerate().fold(0u16, |s, (i, &v)| {
        if (v - lo) / (hi - lo) > 0.5 {
            s | (1 << i)
        } else {
            s
        }
    })
}
