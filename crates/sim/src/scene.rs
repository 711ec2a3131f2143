//! What the renderer draws: oriented boxes with a colour and an object id.

use rapier3d::math::{Pose, Vec3};

/// Object ids written into the id mask (`u16`). The agent never sees them.
pub mod object_id {
    /// Nothing was hit (sky above the walls).
    pub const NONE: u16 = 0;
    /// The floor.
    pub const FLOOR: u16 = 1;
    /// An arena wall.
    pub const WALL: u16 = 2;
    /// The Pioneer P3DX.
    pub const PIONEER: u16 = 3;
    /// Marta's own body (torso, arms, legs, seat).
    pub const MARTA_BODY: u16 = 4;
    /// Screen k has id `SCREEN_BASE + k` (stage 4's world, at most 8).
    pub const SCREEN_BASE: u16 = 8;
    /// Block k has id `BLOCK_BASE + k`.
    pub const BLOCK_BASE: u16 = 16;

    /// The id of block `k`.
    pub fn block(k: u32) -> u16 {
        BLOCK_BASE + k as u16
    }

    /// The id of screen `k`.
    pub fn screen(k: usize) -> u16 {
        SCREEN_BASE + k as u16
    }

    /// Whether `id` is a screen's.
    pub fn is_screen(id: u16) -> bool {
        (SCREEN_BASE..BLOCK_BASE).contains(&id)
    }

    /// A short name for an id, for logs and legends.
    pub fn name(id: u16) -> String {
        match id {
            NONE => "none".into(),
            FLOOR => "floor".into(),
            WALL => "wall".into(),
            PIONEER => "pioneer".into(),
            MARTA_BODY => "marta-body".into(),
            k if k >= BLOCK_BASE => format!("block {}", k - BLOCK_BASE),
            k if is_screen(k) => format!("screen {}", k - SCREEN_BASE),
            other => format!("id {other}"),
        }
    }
}

/// One box of the scene: its pose, half extents, linear RGB colour and id.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneBox {
    /// Pose of the box centre in the world frame.
    pub pose: Pose,
    /// Half extents along the box's local axes, metres.
    pub half_extents: Vec3,
    /// Colour, each channel in [0, 1].
    pub color: [f32; 3],
    /// Object id for the mask.
    pub id: u16,
}
