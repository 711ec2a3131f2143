//! Working memory: the state, a `u16` read off the salience map.

use crate::CELLS;

/// Encodes the state: max-pool L with a 4×4 kernel and stride 4, min-max normalise
/// the 4×4 grid and set bit `row * 4 + col` where the value exceeds 0.5. A flat grid
/// (max = min) is state 0.
pub fn encode(salience: &[f32; CELLS]) -> u16 {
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
