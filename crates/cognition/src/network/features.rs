//! The network's input: what one step shows it, as 275 numbers.

use crate::CELLS;
use marta_vocab::Emphasis;

/// Inputs of the network: the salience cells, the state's bits and the emphasis.
pub const INPUTS: usize = CELLS + 16 + 3;

/// The input for one step: the 256 salience cells L (row-major, as given), the
/// state's 16 bits (0 or 1, bit 0 first), then the emphasis one-hot in the order
/// colour, distance, region (all zero for none).
pub fn features(salience: &[f32; CELLS], state: u16, emphasis: Option<Emphasis>) -> Vec<f32> {
    let mut x = Vec::with_capacity(INPUTS);
    x.extend_from_slice(salience);
    x.extend((0..16).map(|i| f32::from((state >> i) & 1)));
    let hot = emphasis.map_or(0, |e| e as usize);
    x.extend((1..=3).map(|k| if k == hot { 1.0 } else { 0.0 }));
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_cells_then_bits_then_emphasis() {
        let mut l = [0.0f32; CELLS];
        l[7] = 0.5;
        let x = features(&l, 0b1000_0000_0000_0101, Some(Emphasis::Distance));
        assert_eq!(x.len(), INPUTS);
        assert_eq!(x[7], 0.5);
        let bits = &x[CELLS..CELLS + 16];
        assert_eq!(bits[0], 1.0);
        assert_eq!(bits[1], 0.0);
        assert_eq!(bits[2], 1.0);
        assert_eq!(bits[15], 1.0);
        assert_eq!(&x[CELLS + 16..], &[0.0, 1.0, 0.0]);
        assert_eq!(&features(&l, 0, None)[CELLS + 16..], &[0.0, 0.0, 0.0]);
    }
}
