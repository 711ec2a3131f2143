//! The 16×16 grid every attention map lives on.

pub use marta_vocab::grid::{CELLS, SIDE};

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
