//! The five regions of the visual field, on the 16×16 attention grid.

use crate::grid::SIDE;
use crate::{CodeError, codes};
use serde::{Deserialize, Serialize};

/// One of the five regions of the visual field: the four quadrants (rows 0–7 and
/// 8–15 by columns 0–7 and 8–15, numbered row-major) and the centre (rows and columns
/// 4–11). Cells are numbered `row * 16 + col`.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Region {
    /// Quadrant 0: rows 0–7, columns 0–7.
    TopLeft = 0,
    /// Quadrant 1: rows 0–7, columns 8–15.
    TopRight = 1,
    /// Quadrant 2: rows 8–15, columns 0–7.
    BottomLeft = 2,
    /// Quadrant 3: rows 8–15, columns 8–15.
    BottomRight = 3,
    /// The centre, which overlaps all four quadrants.
    Centre = 4,
}
codes!(Region {
    TopLeft,
    TopRight,
    BottomLeft,
    BottomRight,
    Centre
});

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

    /// Whether (row, col) lies inside the region.
    pub fn contains(self, row: usize, col: usize) -> bool {
        self.distance(row, col) == 0
    }

    /// Whether cell `row * 16 + col` lies inside the region.
    pub fn contains_cell(self, cell: usize) -> bool {
        self.contains(cell / SIDE, cell % SIDE)
    }

    /// The quadrant that holds (row, col).
    pub fn quadrant_of(row: usize, col: usize) -> Self {
        match (row >= 8, col >= 8) {
            (false, false) => Region::TopLeft,
            (false, true) => Region::TopRight,
            (true, false) => Region::BottomLeft,
            (true, true) => Region::BottomRight,
        }
    }

    /// The quadrant that holds cell `row * 16 + col`.
    pub fn quadrant_of_cell(cell: usize) -> Self {
        Self::quadrant_of(cell / SIDE, cell % SIDE)
    }

    /// The region a cell at (row, col) is said to lie in: the centre where the centre
    /// holds it, else its quadrant.
    pub fn of(row: usize, col: usize) -> Self {
        if Region::Centre.contains(row, col) {
            Region::Centre
        } else {
            Self::quadrant_of(row, col)
        }
    }

    /// The cells of the 4×4 state grid (4×4 blocks of the 16×16 grid) it covers.
    pub fn state_cells(self) -> [usize; 4] {
        match self {
            Region::TopLeft => [0, 1, 4, 5],
            Region::TopRight => [2, 3, 6, 7],
            Region::BottomLeft => [8, 9, 12, 13],
            Region::BottomRight => [10, 11, 14, 15],
            Region::Centre => [5, 6, 9, 10],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_and_row_col_conventions_agree() {
        for r in Region::ALL {
            for cell in 0..256 {
                assert_eq!(r.contains_cell(cell), r.contains(cell / 16, cell % 16));
            }
            let blocks: Vec<usize> = (0..256)
                .filter(|&c| r.contains_cell(c))
                .map(|c| (c / 16 / 4) * 4 + (c % 16) / 4)
                .collect();
            for s in r.state_cells() {
                assert!(blocks.contains(&s), "{r:?} covers state cell {s}");
            }
        }
        assert_eq!(Region::quadrant_of_cell(8), Region::TopRight);
    }
}
