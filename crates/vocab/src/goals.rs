//! Volition's goals: what top-down attention looks for when a map is emphasised.

use crate::Region;

/// The goals volition hands to top-down attention: a colour, a distance and a region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goals {
    /// Goal colour, RGB 0–255.
    pub color: [f32; 3],
    /// Goal distance, metres (> 0).
    pub distance: f32,
    /// Goal region.
    pub region: Region,
}
