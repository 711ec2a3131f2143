//! The arena: floor, walls and the seeded layout of blue and green blocks.

use super::Physics;
use super::marta::{ENV_GROUP, MARTA_GROUP, PIONEER_GROUP};
use crate::config::WorldConfig;
use crate::scene::{SceneBox, object_id};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rapier3d::math::{Pose, Rot3, Vec3};
use rapier3d::prelude::*;

const FLOOR: [f32; 3] = [0.55, 0.55, 0.55];
const WALL: [f32; 3] = [0.8, 0.78, 0.72];
const BLUE: [f32; 3] = [0.1, 0.2, 0.85];
const GREEN: [f32; 3] = [0.1, 0.7, 0.2];
/// A screen's dull brown-grey: near grey, so that it is no object by colour.
const SCREEN: [f32; 3] = [0.36, 0.32, 0.28];
/// Thickness of the walls, metres.
const WALL_THICKNESS: f32 = 0.1;
/// Gap kept between blocks and from the walls, metres.
const BLOCK_GAP: f32 = 0.3;

/// One block of the layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockInfo {
    /// Index k (its id is `object_id::block(k)`).
    pub index: u32,
    /// Pose of its centre.
    pub pose: Pose,
    /// Half extents, metres.
    pub half_extents: Vec3,
    /// Colour in [0, 1].
    pub color: [f32; 3],
}

/// Seeded from `world.layout_seed`: the scene is fixed across episodes, as the
/// paper's CoppeliaSim scene was.
pub(crate) fn place_blocks(cfg: &WorldConfig) -> Vec<BlockInfo> {
    let mut rng = StdRng::seed_from_u64(cfg.layout_seed);
    let half = cfg.arena_size / 2.0;
    let [cx, cy] = cfg.arena_center;
    let b = &cfg.blocks;
    let mut blocks: Vec<BlockInfo> = Vec::new();
    let mut tries = 0;
    while (blocks.len() as u32) < b.count && tries < 10_000 {
        tries += 1;
        let size = |rng: &mut StdRng| rng.random_range(b.min_size..=b.max_size) / 2.0;
        let he = Vec3::new(size(&mut rng), size(&mut rng), size(&mut rng));
        let r = he.x.hypot(he.y);
        let margin = WALL_THICKNESS / 2.0 + BLOCK_GAP + r;
        if half - margin <= 0.0 {
            break;
        }
        let x = cx + rng.random_range(-(half - margin)..(half - margin));
        let y = cy + rng.random_range(-(half - margin)..(half - margin));
        let yaw = rng.random_range(0.0..std::f32::consts::PI);
        if x.hypot(y) < cfg.clear_zone + r {
            continue;
        }
        let behind_screen = cfg.screens.iter().any(|s| {
            let reach = (s.size[0].hypot(s.size[1])) / 2.0;
            (s.center[0] - x).hypot(s.center[1] - y) < reach + r + BLOCK_GAP
        });
        if behind_screen || on_route(cfg, x, y, r) {
            continue;
        }
        let clear = blocks.iter().all(|o| {
            let ro = o.half_extents.x.hypot(o.half_extents.y);
            (o.pose.translation.x - x).hypot(o.pose.translation.y - y) > r + ro + BLOCK_GAP
        });
        if !clear {
            continue;
        }
        let index = blocks.len() as u32;
        blocks.push(BlockInfo {
            index,
            pose: Pose::from_parts(Vec3::new(x, y, he.z), Rot3::from_rotation_z(yaw)),
            half_extents: he,
            color: if index.is_multiple_of(2) { BLUE } else { GREEN },
        });
    }
    blocks
}

/// Whether a block of radius `r` at `(x, y)` would stand in the way of the Pioneer's
/// route (its legs, looping back to the first waypoint).
fn on_route(cfg: &WorldConfig, x: f32, y: f32, r: f32) -> bool {
    let Some(route) = &cfg.pioneer.route else {
        return false;
    };
    let clearance = super::pioneer::HALF_EXTENTS
        .x
        .hypot(super::pioneer::HALF_EXTENTS.y)
        + r
        + 0.1;
    let legs = route.iter().zip(route.iter().cycle().skip(1));
    legs.take(route.len()).any(|(a, b)| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let t =
            (((x - a[0]) * dx + (y - a[1]) * dy) / (dx * dx + dy * dy).max(1e-9)).clamp(0.0, 1.0);
        (a[0] + t * dx - x).hypot(a[1] + t * dy - y) < clearance
    })
}

/// Inserts the floor, the walls and the blocks as fixed colliders, and lists them as
/// scene boxes.
pub(crate) fn build_arena(
    cfg: &WorldConfig,
    blocks: &[BlockInfo],
    physics: &mut Physics,
    out: &mut Vec<SceneBox>,
) {
    let groups = InteractionGroups::new(
        ENV_GROUP,
        MARTA_GROUP | PIONEER_GROUP,
        InteractionTestMode::And,
    );
    let mut add = |pose: Pose, he: Vec3, color: [f32; 3], id: u16| {
        physics.colliders.insert(
            ColliderBuilder::cuboid(he.x, he.y, he.z)
                .position(pose)
                .friction(1.0)
                .collision_groups(groups)
                .user_data(id as u128),
        );
        out.push(SceneBox {
            pose,
            half_extents: he,
            color,
            id,
        });
    };
    let half = cfg.arena_size / 2.0;
    let [cx, cy] = cfg.arena_center;
    let t = WALL_THICKNESS / 2.0;
    let h = cfg.wall_height / 2.0;
    add(
        Pose::from_translation(Vec3::new(cx, cy, -0.05)),
        Vec3::new(half + 2.0 * t, half + 2.0 * t, 0.05),
        FLOOR,
        object_id::FLOOR,
    );
    for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
        let centre = Vec3::new(cx + dx * (half + t), cy + dy * (half + t), h);
        let he = if dx != 0.0 {
            Vec3::new(t, half + 2.0 * t, h)
        } else {
            Vec3::new(half + 2.0 * t, t, h)
        };
        add(Pose::from_translation(centre), he, WALL, object_id::WALL);
    }
    for b in blocks {
        add(b.pose, b.half_extents, b.color, object_id::block(b.index));
    }
    for (k, s) in cfg.screens.iter().enumerate() {
        let [t, w, h] = s.size;
        let pose = Pose::from_parts(
            Vec3::new(s.center[0], s.center[1], h / 2.0),
            Rot3::from_rotation_z(s.yaw),
        );
        add(pose, Vec3::new(t, w, h) / 2.0, SCREEN, object_id::screen(k));
    }
}
