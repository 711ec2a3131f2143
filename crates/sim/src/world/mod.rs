//! The simulated world: Marta seated with a motorised neck, the walled arena, the
//! blocks and the Braitenberg Pioneer, stepped by rapier.

mod layout;
mod marta;
mod pioneer;

pub use layout::BlockInfo;
pub use marta::head_chain;
pub use pioneer::{PioneerState, SONAR_ANGLES, SONAR_COUNT};

use crate::config::SimConfig;
use crate::scene::SceneBox;
use marta_vocab::JointLimit;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rapier3d::math::{Pose, Vec3};
use rapier3d::prelude::*;

/// Targets for the two neck motors, radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointTargets {
    /// Neck yaw target (positive turns left).
    pub yaw: f32,
    /// Head pitch target (positive looks down).
    pub pitch: f32,
}

/// What one agent step did to the world.
#[derive(Debug, Clone, PartialEq)]
pub struct StepInfo {
    /// Agent steps since the last reset.
    pub step: u64,
    /// Measured neck yaw, radians.
    pub yaw: f32,
    /// Measured head pitch, radians.
    pub pitch: f32,
    /// The (clamped) targets the motors drove to.
    pub targets: JointTargets,
    /// Camera pose in the world frame (looks along its local +x, up is local +z).
    pub camera: Pose,
    /// The Pioneer's planar state.
    pub pioneer: PioneerState,
    /// The blocks (static; repeated here so a step is self-contained).
    pub blocks: Vec<BlockInfo>,
    /// Marta fell: camera below 0.35 m, torso tilted more than 45°, or the head
    /// pitched down past `fall_pitch`.
    pub fell: bool,
    /// A requested target lay beyond a joint limit (it was clamped): the first of yaw
    /// and pitch that did.
    pub limit: Option<JointLimit>,
    /// A screen stands between the camera and the Pioneer's centre.
    pub pioneer_hidden: bool,
    /// The Pioneer's centre lies in the gaze cone (within half the field of view of
    /// the camera's axis, the smaller axis's).
    pub pioneer_in_gaze: bool,
}

impl StepInfo {
    /// The camera pose as a Frame carries it: `[x, y, z, qx, qy, qz, qw]`.
    pub fn camera_array(&self) -> [f32; 7] {
        let (t, r) = (self.camera.translation, self.camera.rotation);
        [t.x, t.y, t.z, r.x, r.y, r.z, r.w]
    }
}

/// The limit a target lies beyond, if any.
fn exceeded(
    target: f32,
    [lo, hi]: [f32; 2],
    low: JointLimit,
    high: JointLimit,
) -> Option<JointLimit> {
    if target < lo {
        Some(low)
    } else if target > hi {
        Some(high)
    } else {
        None
    }
}

/// Camera height below which Marta counts as fallen, metres.
pub const FALL_HEIGHT: f32 = 0.35;
/// Torso tilt above which Marta counts as fallen, radians (45°).
pub const FALL_TILT: f32 = std::f32::consts::FRAC_PI_4;

/// The rapier sets and pipelines of one world.
struct Physics {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    ccd: CCDSolver,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
}

impl Physics {
    fn new(dt: f32) -> Self {
        let params = IntegrationParameters {
            dt,
            ..IntegrationParameters::default()
        };
        Self {
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            pipeline: PhysicsPipeline::new(),
            params,
        }
    }

    fn step(&mut self) {
        self.pipeline.step(
            Vec3::new(0.0, 0.0, -9.81),
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }

    fn query<'a>(&'a self, filter: QueryFilter<'a>) -> QueryPipeline<'a> {
        self.broad_phase.as_query_pipeline(
            self.narrow_phase.query_dispatcher(),
            &self.bodies,
            &self.colliders,
            filter,
        )
    }
}

/// Marta's world. Build it with [`World::new`], start an episode with
/// [`World::reset`], and advance it one agent step with [`World::step`].
pub struct World {
    config: SimConfig,
    physics: Physics,
    marta: marta::Marta,
    pioneer: pioneer::Pioneer,
    /// Static boxes (floor, walls, blocks) for the renderer.
    static_boxes: Vec<SceneBox>,
    info: StepInfo,
}

impl World {
    /// Builds the world from a validated configuration and resets it with `seed`.
    pub fn new(config: &SimConfig, seed: u64) -> Self {
        let blocks = layout::place_blocks(&config.world);
        let (physics, marta, pioneer, static_boxes) = Self::build(config, &blocks, seed);
        let mut world = Self {
            config: config.clone(),
            physics,
            marta,
            pioneer,
            static_boxes,
            info: StepInfo {
                step: 0,
                yaw: 0.0,
                pitch: 0.0,
                targets: JointTargets::default(),
                camera: Pose::IDENTITY,
                pioneer: PioneerState::default(),
                blocks,
                fell: false,
                limit: None,
                pioneer_hidden: false,
                pioneer_in_gaze: false,
            },
        };
        world.refresh_info(None);
        world.info.targets = JointTargets {
            yaw: world.info.yaw,
            pitch: world.info.pitch,
        };
        world
    }

    fn build(
        cfg: &SimConfig,
        blocks: &[BlockInfo],
        seed: u64,
    ) -> (Physics, marta::Marta, pioneer::Pioneer, Vec<SceneBox>) {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut physics = Physics::new(cfg.physics.step_seconds / cfg.physics.substeps as f32);
        let mut static_boxes = Vec::new();
        layout::build_arena(&cfg.world, blocks, &mut physics, &mut static_boxes);
        let marta = marta::Marta::build(&cfg.world.marta, &mut rng, &mut physics);
        let pioneer = pioneer::Pioneer::build(&cfg.world, blocks, &mut rng, &mut physics);
        // One settling sub-step fills the broad phase that the sonar queries.
        physics.step();
        (physics, marta, pioneer, static_boxes)
    }

    /// The configuration this world was built from.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Starts a new episode: rebuilds the physics, puts Marta at her start pose with
    /// seeded joint noise and places the Pioneer (at random unless its start is fixed).
    pub fn reset(&mut self, seed: u64) -> &StepInfo {
        let (physics, marta, pioneer, static_boxes) =
            Self::build(&self.config, &self.info.blocks, seed);
        self.physics = physics;
        self.marta = marta;
        self.pioneer = pioneer;
        self.static_boxes = static_boxes;
        self.info.step = 0;
        self.refresh_info(None);
        self.info.targets = JointTargets {
            yaw: self.info.yaw,
            pitch: self.info.pitch,
        };
        &self.info
    }

    /// One agent step: drive the neck motors toward `targets` (clamped to the joint
    /// limits; `limit` reports a clamp) and advance the physics and the
    /// Pioneer by `physics.step_seconds`.
    pub fn step(&mut self, targets: JointTargets) -> &StepInfo {
        let m = &self.config.world.marta;
        let clamped = JointTargets {
            yaw: targets.yaw.clamp(m.yaw_limits[0], m.yaw_limits[1]),
            pitch: targets.pitch.clamp(m.pitch_limits[0], m.pitch_limits[1]),
        };
        let limit = exceeded(
            targets.yaw,
            m.yaw_limits,
            JointLimit::YawLow,
            JointLimit::YawHigh,
        )
        .or(exceeded(
            targets.pitch,
            m.pitch_limits,
            JointLimit::PitchLow,
            JointLimit::PitchHigh,
        ));
        let dt = self.physics.params.dt;
        for _ in 0..self.config.physics.substeps {
            self.marta.servo(&mut self.physics, clamped, dt);
            self.pioneer.advance(&mut self.physics, dt);
            self.physics.step();
        }
        self.info.step += 1;
        self.info.targets = clamped;
        self.refresh_info(limit);
        &self.info
    }

    fn refresh_info(&mut self, limit: Option<JointLimit>) {
        let (yaw, pitch) = self.marta.joint_angles();
        let camera = self.marta.camera(&self.physics);
        let tilt = self.marta.torso_tilt(&self.physics);
        let info = &mut self.info;
        info.yaw = yaw;
        info.pitch = pitch;
        info.camera = camera;
        info.pioneer = self.pioneer.state;
        info.fell = camera.translation.z < FALL_HEIGHT
            || tilt > FALL_TILT
            || pitch > self.config.world.marta.fall_pitch;
        info.limit = limit;
        let centre = self.pioneer.state.pose().translation;
        info.pioneer_hidden = !self.config.world.screens.is_empty()
            && screened(&self.physics, camera.translation, centre);
        let to = centre - camera.translation;
        let axis = camera.rotation * Vec3::X;
        info.pioneer_in_gaze = axis.angle_between(to) <= self.config.camera.gaze_cone();
    }

    /// The state after the last reset or step.
    pub fn info(&self) -> &StepInfo {
        &self.info
    }

    /// Fills `out` with every visible box (cleared first; reuse it to avoid
    /// allocating per frame).
    pub fn scene(&self, out: &mut Vec<SceneBox>) {
        out.clear();
        out.extend_from_slice(&self.static_boxes);
        self.marta.scene(&self.physics, out);
        self.pioneer.scene(out);
    }

    /// Applies an impulse (N·s) at Marta's shoulders: an external shove, for
    /// disturbance experiments and fall tests.
    pub fn shove_shoulders(&mut self, impulse: Vec3) {
        if let Some(rb) = self.physics.bodies.get_mut(self.marta.torso) {
            let shoulders = rb.position().transform_point(marta::SHOULDERS);
            rb.apply_impulse_at_point(impulse, shoulders, true);
        }
    }

    /// Moves the Pioneer to `(x, y, heading)` (no overlap check): for scenarios and
    /// tests that need it at a known pose.
    pub fn place_pioneer(&mut self, x: f32, y: f32, heading: f32) {
        self.pioneer.teleport(&mut self.physics, x, y, heading);
        self.info.pioneer = self.pioneer.state;
    }

    /// Tilt of Marta's torso from the vertical, radians.
    pub fn torso_tilt(&self) -> f32 {
        self.marta.torso_tilt(&self.physics)
    }
}

/// Whether a screen lies on the segment from `eye` to `target`.
fn screened(physics: &Physics, eye: Vec3, target: Vec3) -> bool {
    let to = target - eye;
    let length = to.length();
    if length <= f32::EPSILON {
        return false;
    }
    let screen = |_: ColliderHandle, c: &Collider| crate::object_id::is_screen(c.user_data as u16);
    let filter = QueryFilter::default().predicate(&screen);
    let ray = Ray::new(eye, to / length);
    physics.query(filter).cast_ray(&ray, length, true).is_some()
}

/// Half extents of the Pioneer's body, metres.
pub fn pioneer_half_extents() -> Vec3 {
    pioneer::HALF_EXTENTS
}
