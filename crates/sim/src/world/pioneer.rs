//! The red Pioneer P3DX: a kinematic differential-drive robot with 16 sonar rays and
//! a Braitenberg controller that steers it away from walls, blocks and Marta.

use super::Physics;
use super::layout::BlockInfo;
use super::marta::{ENV_GROUP, MARTA_GROUP, PIONEER_GROUP, wrap_angle};
use crate::config::WorldConfig;
use crate::scene::{SceneBox, object_id};
use rand::RngExt;
use rand::rngs::StdRng;
use rapier3d::math::{Pose, Rot3, Vec3};
use rapier3d::parry::query::intersection_test;
use rapier3d::prelude::*;

/// Half extents of the P3DX body: 0.455 × 0.381 × 0.237 m.
pub const HALF_EXTENTS: Vec3 = Vec3::new(0.2275, 0.1905, 0.1185);
/// Distance between the wheels, metres.
const WHEEL_BASE: f32 = 0.33;
/// Height of the sonar ring, metres (low enough to see the smallest block).
const SONAR_HEIGHT: f32 = 0.06;
/// Number of sonar rays.
pub const SONAR_COUNT: usize = 16;
/// Sonar directions in the robot frame, degrees: 8 facing forward from left to right,
/// then 8 facing back from right to left, as on the real P3DX.
pub const SONAR_ANGLES: [f32; SONAR_COUNT] = [
    90.0, 50.0, 30.0, 10.0, -10.0, -30.0, -50.0, -90.0, -90.0, -130.0, -150.0, -170.0, 170.0,
    150.0, 130.0, 90.0,
];
/// Braitenberg weights of the front sonars on the left and right wheel (CoppeliaSim's
/// P3DX demo): an obstacle on one side slows the opposite wheel most.
const W_LEFT: [f32; 8] = [-0.2, -0.4, -0.6, -0.8, -1.0, -1.2, -1.4, -1.6];
const W_RIGHT: [f32; 8] = [-1.6, -1.4, -1.2, -1.0, -0.8, -0.6, -0.4, -0.2];
/// A detection behind pushes both wheels forward by this share of the speed.
const W_REAR: f32 = 0.5;
const RED: [f32; 3] = [0.85, 0.08, 0.06];
const TYRE: [f32; 3] = [0.08, 0.08, 0.08];

/// The Pioneer's planar state and its last sonar readings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PioneerState {
    /// Position of its centre on the floor, metres.
    pub x: f32,
    /// Position of its centre on the floor, metres.
    pub y: f32,
    /// Heading, radians (0 faces +x).
    pub heading: f32,
    /// Sonar detections in [0, 1], 1 when near.
    pub sonar: [f32; SONAR_COUNT],
}

impl PioneerState {
    /// The body pose (centre of the box) in the world frame.
    pub fn pose(&self) -> Pose {
        Pose::from_parts(
            Vec3::new(self.x, self.y, HALF_EXTENTS.z),
            Rot3::from_rotation_z(self.heading),
        )
    }
}

pub(crate) struct Pioneer {
    body: RigidBodyHandle,
    pub state: PioneerState,
    speed: f32,
    range: f32,
    gain: f32,
    /// Turning direction while escaping a head-on obstacle.
    escape: Option<f32>,
    /// The route's waypoints and the index of the next (stage 4's world).
    route: Vec<[f32; 2]>,
    next: usize,
}

/// A waypoint counts as reached within this distance, metres.
const WAYPOINT_REACHED: f32 = 0.15;

/// Each sonar ray in the body's frame: its direction, and how far from the centre it
/// leaves the hull (rays start on the outline, so the range counts from the hull).
/// Computed once: every sub-step of every world casts the same 16.
static SONAR_RAYS: std::sync::LazyLock<[(Vec3, f32); SONAR_COUNT]> =
    std::sync::LazyLock::new(|| {
        SONAR_ANGLES.map(|deg| {
            let (s, c) = deg.to_radians().sin_cos();
            let edge = (HALF_EXTENTS.x / c.abs().max(1e-6)).min(HALF_EXTENTS.y / s.abs().max(1e-6));
            (Vec3::new(c, s, 0.0), edge)
        })
    });

/// The Pioneer's query groups: it senses the environment and Marta's body.
fn sensing() -> InteractionGroups {
    InteractionGroups::new(
        PIONEER_GROUP,
        ENV_GROUP | MARTA_GROUP,
        InteractionTestMode::And,
    )
}

impl Pioneer {
    /// Places the Pioneer at its configured start, or at random in the free arena, then
    /// jitters it when the configuration asks.
    pub fn build(
        cfg: &WorldConfig,
        blocks: &[BlockInfo],
        rng: &mut StdRng,
        physics: &mut Physics,
    ) -> Self {
        let (mut x, mut y, mut heading) = match cfg.pioneer.start {
            Some([x, y, h]) => (x, y, h),
            None => random_start(cfg, blocks, rng),
        };
        // Drawn only when asked for, so that a world without jitter keeps its bits.
        if let Some([metres, degrees]) = cfg.pioneer.jitter {
            let turn = degrees.to_radians();
            x += rng.random_range(-metres..=metres);
            y += rng.random_range(-metres..=metres);
            heading = wrap_angle(heading + rng.random_range(-turn..=turn));
        }
        let state = PioneerState {
            x,
            y,
            heading,
            sonar: [0.0; SONAR_COUNT],
        };
        let body = physics
            .bodies
            .insert(RigidBodyBuilder::kinematic_position_based().pose(state.pose()));
        physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(HALF_EXTENTS.x, HALF_EXTENTS.y, HALF_EXTENTS.z)
                .collision_groups(InteractionGroups::new(
                    PIONEER_GROUP,
                    MARTA_GROUP,
                    InteractionTestMode::And,
                ))
                .user_data(object_id::PIONEER as u128),
            body,
            &mut physics.bodies,
        );
        Self {
            body,
            state,
            speed: cfg.pioneer.speed,
            range: cfg.pioneer.sonar_range,
            gain: cfg.pioneer.avoid_gain,
            escape: None,
            route: cfg.pioneer.route.clone().unwrap_or_default(),
            next: 0,
        }
    }

    /// One sub-step along the route: turn toward the next waypoint at most at the
    /// Braitenberg's turn rate, drive forward, and take the one after when it is
    /// reached.
    fn follow_route(&mut self, physics: &mut Physics, dt: f32) {
        let v = self.speed;
        let s = self.state;
        let [tx, ty] = self.route[self.next];
        if (tx - s.x).hypot(ty - s.y) < WAYPOINT_REACHED {
            self.next = (self.next + 1) % self.route.len();
        }
        let [tx, ty] = self.route[self.next];
        let max_turn = 4.0 * v / WHEEL_BASE * dt;
        let turn = wrap_angle((ty - s.y).atan2(tx - s.x) - s.heading).clamp(-max_turn, max_turn);
        let heading = wrap_angle(s.heading + turn);
        self.state.heading = heading;
        self.state.x += v * dt * heading.cos();
        self.state.y += v * dt * heading.sin();
        if let Some(rb) = physics.bodies.get_mut(self.body) {
            rb.set_next_kinematic_position(self.state.pose());
        }
    }

    /// Casts the 16 sonar rays from the current pose.
    fn sense(&mut self, physics: &Physics) {
        let filter = QueryFilter::default()
            .groups(sensing())
            .exclude_rigid_body(self.body);
        let query = physics.query(filter);
        let rot = Rot3::from_rotation_z(self.state.heading);
        let centre = Vec3::new(self.state.x, self.state.y, SONAR_HEIGHT);
        for (i, &(local, edge)) in SONAR_RAYS.iter().enumerate() {
            let dir = rot * local;
            let ray = Ray::new(centre + dir * edge, dir);
            self.state.sonar[i] = match query.cast_ray(&ray, self.range, true) {
                Some((_, toi)) => (1.0 - toi / self.range).clamp(0.0, 1.0),
                None => 0.0,
            };
        }
    }

    /// Whether the body at `(x, y, heading)` would overlap anything it senses.
    fn blocked(&self, physics: &Physics, x: f32, y: f32, heading: f32) -> bool {
        let filter = QueryFilter::default()
            .groups(sensing())
            .exclude_rigid_body(self.body);
        // Lifted 1 cm so that resting on the floor is not an overlap.
        let shape = Cuboid::new(HALF_EXTENTS - Vec3::new(0.0, 0.0, 0.01));
        let pose = Pose::from_parts(
            Vec3::new(x, y, HALF_EXTENTS.z + 0.01),
            Rot3::from_rotation_z(heading),
        );
        physics
            .query(filter)
            .intersect_shape(pose, &shape)
            .next()
            .is_some()
    }

    /// One physics sub-step of the Braitenberg controller: sense, steer, move unless
    /// the move would overlap an obstacle (then turn in place, or stay).
    pub fn advance(&mut self, physics: &mut Physics, dt: f32) {
        if self.speed <= 0.0 {
            return;
        }
        if !self.route.is_empty() {
            return self.follow_route(physics, dt);
        }
        self.sense(physics);
        let d = &self.state.sonar;
        let v = self.speed;
        let rear = d[8..].iter().copied().fold(0.0, f32::max) * W_REAR;
        let mut vl = 1.0 + rear;
        let mut vr = 1.0 + rear;
        for i in 0..8 {
            vl += self.gain * W_LEFT[i] * d[i];
            vr += self.gain * W_RIGHT[i] * d[i];
        }
        let (mut fwd, mut omega) = (v * (vl + vr) / 2.0, v * (vr - vl) / WHEEL_BASE);
        let max_turn = 4.0 * v / WHEEL_BASE;
        let left: f32 = d[..4].iter().sum();
        let right: f32 = d[4..8].iter().sum();
        // Head-on the wheels cancel: turn in place away from the nearer side, and keep
        // that direction until the way ahead is clear (no left-right dithering).
        let away = *self
            .escape
            .get_or_insert(if left > right { -1.0 } else { 1.0 });
        if fwd < 0.0 {
            fwd = 0.0;
            omega = away * max_turn;
        } else if fwd > 0.5 * v {
            self.escape = None;
        }
        omega = omega.clamp(-max_turn, max_turn);
        let s = self.state;
        let heading = wrap_angle(s.heading + omega * dt);
        let (sin, cos) = heading.sin_cos();
        let turn = wrap_angle(s.heading + away * max_turn * dt);
        let (back_x, back_y) = (
            s.x - v * dt * s.heading.cos(),
            s.y - v * dt * s.heading.sin(),
        );
        // Steered move first; when wedged, turn in place; then back off.
        let candidates = [
            (s.x + fwd * dt * cos, s.y + fwd * dt * sin, heading),
            (s.x, s.y, heading),
            (s.x, s.y, turn),
            (back_x, back_y, turn),
            (back_x, back_y, s.heading),
        ];
        if let Some(&(x, y, h)) = candidates
            .iter()
            .find(|&&(x, y, h)| !self.blocked(physics, x, y, h))
        {
            self.state.x = x;
            self.state.y = y;
            self.state.heading = h;
        }
        if let Some(rb) = physics.bodies.get_mut(self.body) {
            rb.set_next_kinematic_position(self.state.pose());
        }
    }

    /// Puts the Pioneer at a pose at once.
    pub fn teleport(&mut self, physics: &mut Physics, x: f32, y: f32, heading: f32) {
        self.state.x = x;
        self.state.y = y;
        self.state.heading = heading;
        if let Some(rb) = physics.bodies.get_mut(self.body) {
            rb.set_position(self.state.pose(), true);
        }
    }

    /// Appends the body and the wheels to `out`.
    pub fn scene(&self, out: &mut Vec<SceneBox>) {
        let pose = self.state.pose();
        let body_he = Vec3::new(HALF_EXTENTS.x, 0.14, 0.09);
        out.push(SceneBox {
            pose: pose * Pose::from_translation(Vec3::new(0.0, 0.0, HALF_EXTENTS.z - 0.09)),
            half_extents: body_he,
            color: RED,
            id: object_id::PIONEER,
        });
        for side in [1.0, -1.0] {
            out.push(SceneBox {
                pose: pose
                    * Pose::from_translation(Vec3::new(0.0, side * 0.165, 0.0975 - HALF_EXTENTS.z)),
                half_extents: Vec3::new(0.0975, 0.025, 0.0975),
                color: TYRE,
                id: object_id::PIONEER,
            });
        }
    }
}

/// A random pose in the arena, clear of Marta, the walls and the blocks.
fn random_start(cfg: &WorldConfig, blocks: &[BlockInfo], rng: &mut StdRng) -> (f32, f32, f32) {
    let half = cfg.arena_size / 2.0;
    let [cx, cy] = cfg.arena_center;
    let radius = HALF_EXTENTS.x.hypot(HALF_EXTENTS.y);
    let inset = half - radius - 0.1;
    // A slightly grown footprint keeps a gap from the blocks.
    let grown = Cuboid::new(HALF_EXTENTS + Vec3::splat(0.1));
    for _ in 0..1000 {
        let x = cx + rng.random_range(-inset..inset);
        let y = cy + rng.random_range(-inset..inset);
        let h = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
        if x.hypot(y) < cfg.clear_zone + radius {
            continue;
        }
        let pose = Pose::from_parts(Vec3::new(x, y, HALF_EXTENTS.z), Rot3::from_rotation_z(h));
        let overlaps = blocks.iter().any(|b| {
            intersection_test(&pose, &grown, &b.pose, &Cuboid::new(b.half_extents))
                .map(|i| i.intersecting)
                .unwrap_or(true)
        });
        if !overlaps {
            return (x, y, h);
        }
    }
    (cx, cy, 0.0)
}
