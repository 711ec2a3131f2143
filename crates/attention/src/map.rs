//! The 16×16 grid every attention map lives on, and its five regions.

use serde::{Deserialize, Serialize};

/// Cells per side of every map.
pub const SIDE: usize = 16;
/// Cells per map.
pub const CELLS: usize = SIDE * SIDE;

/// A 16×16 map, row-major (cell `row * 16 + col`), row 0 at the top of the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Map16(pub [f32; CELLS]);

impl Default for Map16 {
    fn default() -> Self {
        Self([0.0; CELLS])
    }
}

impl Map16 {
    /// The value at (row, col).
    pub fn at(&self, row: usize, col: usize) -> f32 {
        self.0[row * SIDE + col]
    }

    /// Smallest and largest value.
    pub fn min_max(&self) -> (f32, f32) {
        self.0
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// The argmax, row-major, lowest index on ties.
    pub fn argmax(&self) -> (usize, f32) {
        let mut best = (0, self.0[0]);
        for (i, &v) in self.0.iter().enumerate().skip(1) {
            if v > best.1 {
                best = (i, v);
            }
        }
        best
    }
}

/// A bottom-up or top-down feature map.
pub type FeatureMap = Map16;
/// The combined feature map C (weighted mean of the enabled feature maps).
pub type CombinedMap = Map16;
/// The attentional map M (inhibition of return), in [0, 2].
pub type AttentionalMap = Map16;
/// The salience map L = M ⊙ C.
pub type SalienceMap = Map16;

/// One of the five regions of the visual field: the four quadrants (rows 0–7 and 8–15
/// by columns 0–7 and 8–15, numbered row-major) and the centre (rows and columns 4–11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Region {
    /// Quadrant 0.
    TopLeft,
    /// Quadrant 1.
    TopRight,
    /// Quadrant 2.
    BottomLeft,
    /// Quadrant 3.
    BottomRight,
    /// The centre, which overlaps all four quadrants.
    Centre,
}

impl Region {
    /// All five, in index order 0..=4.
    pub const ALL: [Region; 5] = [
        Region::TopLeft,
        Region::TopRight,
        Region::BottomLeft,
        Region::BottomRight,
        Region::Centre,
    ];

    /// Index 0–3 for the quadrants, 4 for the centre.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The region with index `i` (0–4).
    pub fn from_index(i: usize) -> Option<Self> {
        Self::ALL.get(i).copied()
    }

    /// Inclusive (row range, column range) of the region on the 16×16 grid.
    pub fn bounds(self) -> ((usize, usize), (usize, usize)) {
        match self {
            Region::TopLeft => ((0, 7), (0, 7)),
            Region::TopRight => ((0, 7), (8, 15)),
            Region::BottomLeft => ((8, 15), (0, 7)),
            Region::BottomRight => ((8, 15), (8, 15)),
            Region::Centre => ((4, 11), (4, 11)),
        }
    }

    /// Chebyshev distance in cells from (row, col) to the region (0 inside).
    pub fn distance(self, row: usize, col: usize) -> usize {
        let ((r0, r1), (c0, c1)) = self.bounds();
        let d = |v: usize, lo: usize, hi: usize| {
            if v < lo { lo - v } else { v.saturating_sub(hi) }
        };
        d(row, r0, r1).max(d(col, c0, c1))
    }

    /// Whether the cell lies inside the region.
    pub fn contains(self, row: usize, col: usize) -> bool {
        self.distance(row, col) == 0
    }

    /// The quadrant that holds a cell.
    pub fn quadrant_of(row: usize, col: usize) -> Self {
        match (row >= 8, col >= 8) {
            (false, false) => Region::TopLeft,
            (false, true) => Region::TopRight,
            (true, false) => Region::BottomLeft,
            (true, true) => Region::BottomRight,
        }
    }
}
