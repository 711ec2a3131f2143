//! Marta, seated: a torso resting on a seat under gravity, a neck on a yaw joint and a
//! head on a pitch joint, both driven by position motors.

use super::{JointTargets, Physics};
use crate::config::MartaConfig;
use crate::scene::{SceneBox, object_id};
use rand::RngExt;
use rand::rngs::StdRng;
use rapier3d::math::{Pose, Rot3, Vec3};
use rapier3d::prelude::*;

/// Top of the seat, metres.
const SEAT_TOP: f32 = 0.2;
/// Half extents of the torso.
const TORSO_HALF: Vec3 = Vec3::new(0.08, 0.12, 0.145);
/// The shoulders in the torso frame (where a shove lands).
pub(crate) const SHOULDERS: Vec3 = Vec3::new(0.0, 0.0, 0.13);
/// Where the yaw axis meets the torso top (x, z).
const NECK_BASE: Vec3 = Vec3::new(-0.05, 0.0, 0.50);
/// Pitch axis height above the floor.
const PITCH_AXIS_Z: f32 = 0.55;
/// Camera offset in the head frame (the camera sits at 0.58 m at rest).
const CAMERA_IN_HEAD: Vec3 = Vec3::new(0.06, 0.0, 0.03);
/// Marta's skin and clothes, for the parts she can see of herself.
const SKIN: [f32; 3] = [0.85, 0.65, 0.5];
const CLOTH: [f32; 3] = [0.95, 0.85, 0.3];
const SEAT: [f32; 3] = [0.35, 0.25, 0.2];

/// Collision group of everything Marta is made of; her parts never collide with
/// each other (the head is carried by joints, not contacts).
pub(crate) const MARTA_GROUP: Group = Group::GROUP_2;
/// Collision group of the static environment (floor, walls, blocks, seat).
pub(crate) const ENV_GROUP: Group = Group::GROUP_1;
/// Collision group of the Pioneer.
pub(crate) const PIONEER_GROUP: Group = Group::GROUP_3;

/// A rendered part of Marta's body, attached to a collider.
struct Part {
    collider: ColliderHandle,
    half_extents: Vec3,
    color: [f32; 3],
}

/// Handles to Marta's bodies and joints.
pub(crate) struct Marta {
    pub torso: RigidBodyHandle,
    pub neck: RigidBodyHandle,
    pub head: RigidBodyHandle,
    /// Servo state: the joint angles, radians.
    yaw: f32,
    pitch: f32,
    parts: Vec<Part>,
    gain: f32,
    max_speed: f32,
}

impl Marta {
    /// Builds Marta at her start pose with joint noise drawn from `rng`.
    pub fn build(cfg: &MartaConfig, rng: &mut StdRng, physics: &mut Physics) -> Self {
        let n = cfg.joint_noise;
        let yaw0 = rng
            .random_range(-n..=n)
            .clamp(cfg.yaw_limits[0], cfg.yaw_limits[1]);
        let pitch0 = (cfg.start_pitch + rng.random_range(-n..=n))
            .clamp(cfg.pitch_limits[0], cfg.pitch_limits[1]);

        let env = InteractionGroups::new(ENV_GROUP, Group::ALL, InteractionTestMode::And);
        // Marta's body touches the environment but not herself.
        let body_groups = InteractionGroups::new(
            MARTA_GROUP,
            ENV_GROUP | PIONEER_GROUP,
            InteractionTestMode::And,
        );
        let no_contacts =
            InteractionGroups::new(MARTA_GROUP, Group::NONE, InteractionTestMode::And);
        let mut parts = vec![seat(physics, env)];
        let torso = torso(physics, body_groups, &mut parts);
        let torso_pose = Pose::from_translation(Vec3::new(-0.05, 0.0, SEAT_TOP + TORSO_HALF.z));
        let (neck, head) = neck_and_head(physics, &torso_pose, yaw0, pitch0, no_contacts);
        Self {
            torso,
            neck,
            head,
            yaw: yaw0,
            pitch: pitch0,
            parts,
            gain: cfg.servo_gain,
            max_speed: cfg.max_speed,
        }
    }

    /// One physics sub-step of the neck servos: each joint turns toward its target at
    /// `gain · error`, capped at `max_speed`, and the neck and head follow the torso.
    pub fn servo(&mut self, physics: &mut Physics, t: JointTargets, dt: f32) {
        let step = |angle: f32, target: f32| {
            let v = (self.gain * (target - angle)).clamp(-self.max_speed, self.max_speed);
            // Never step past the target.
            let next = angle + v * dt;
            if (target - angle) * (target - next) < 0.0 {
                target
            } else {
                next
            }
        };
        self.yaw = step(self.yaw, t.yaw);
        self.pitch = step(self.pitch, t.pitch);
        let torso = *physics.bodies[self.torso].position();
        let (neck, head) = head_poses(&torso, self.yaw, self.pitch);
        for (h, pose) in [(self.neck, neck), (self.head, head)] {
            if let Some(rb) = physics.bodies.get_mut(h) {
                rb.set_next_kinematic_position(pose);
            }
        }
    }

    /// The joint angles (yaw, pitch), radians.
    pub fn joint_angles(&self) -> (f32, f32) {
        (self.yaw, self.pitch)
    }

    /// The camera pose in the world frame.
    pub fn camera(&self, physics: &Physics) -> Pose {
        *physics.bodies[self.head].position() * head_chain(0.0, 0.0)[2]
    }

    /// Tilt of the torso's up axis from the vertical, radians.
    pub fn torso_tilt(&self, physics: &Physics) -> f32 {
        let up = physics.bodies[self.torso].rotation() * Vec3::Z;
        up.z.clamp(-1.0, 1.0).acos()
    }

    /// Appends Marta's visible parts to `out`.
    pub fn scene(&self, physics: &Physics, out: &mut Vec<SceneBox>) {
        for p in &self.parts {
            out.push(SceneBox {
                pose: *physics.colliders[p.collider].position(),
                half_extents: p.half_extents,
                color: p.color,
                id: object_id::MARTA_BODY,
            });
        }
    }
}

/// The head's joint chain at joint angles (yaw, pitch): the neck (yaw) frame in the
/// torso frame, the head (pitch) frame in the neck frame, and the camera in the head
/// frame. Recordings publish it as the transforms torso → yaw → pitch → camera.
pub fn head_chain(yaw: f32, pitch: f32) -> [Pose; 3] {
    let torso_centre = Vec3::new(-0.05, 0.0, SEAT_TOP + TORSO_HALF.z);
    [
        Pose::from_parts(NECK_BASE - torso_centre, Rot3::from_rotation_z(yaw)),
        Pose::from_parts(
            Vec3::new(0.0, 0.0, PITCH_AXIS_Z - NECK_BASE.z),
            Rot3::from_rotation_y(pitch),
        ),
        Pose::from_translation(CAMERA_IN_HEAD),
    ]
}

/// Poses of the neck (on the yaw axis) and the head (on the pitch axis) for the
/// given torso pose and joint angles.
fn head_poses(torso: &Pose, yaw: f32, pitch: f32) -> (Pose, Pose) {
    let [neck_local, head_local, _] = head_chain(yaw, pitch);
    let neck = *torso * neck_local;
    (neck, neck * head_local)
}

/// Wraps an angle into (−π, π].
pub(crate) fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let w = a.rem_euclid(tau);
    if w > std::f32::consts::PI { w - tau } else { w }
}

/// The seat, part of the fixed environment (inserted first, so handles never move).
fn seat(physics: &mut Physics, env: InteractionGroups) -> Part {
    let seat_half = Vec3::new(0.16, 0.16, SEAT_TOP / 2.0);
    let collider = physics.colliders.insert(
        ColliderBuilder::cuboid(seat_half.x, seat_half.y, seat_half.z)
            .translation(Vec3::new(-0.05, 0.0, SEAT_TOP / 2.0))
            .collision_groups(env)
            .user_data(object_id::MARTA_BODY as u128),
    );
    Part {
        collider,
        half_extents: seat_half,
        color: SEAT,
    }
}

/// The dynamic torso with thighs, shins and arms, resting on the seat.
fn torso(
    physics: &mut Physics,
    groups: InteractionGroups,
    parts: &mut Vec<Part>,
) -> RigidBodyHandle {
    let (bodies, colliders) = (&mut physics.bodies, &mut physics.colliders);
    let torso_half = TORSO_HALF;
    let torso = bodies.insert(RigidBodyBuilder::dynamic().translation(Vec3::new(
        -0.05,
        0.0,
        SEAT_TOP + torso_half.z,
    )));
    // Torso, thighs, shins and arms, in the torso frame (its centre).
    let tz = -torso_half.z; // the seat top in the torso frame
    let shapes: [(Vec3, Vec3, [f32; 3]); 7] = [
        (Vec3::ZERO, torso_half, CLOTH),
        (
            Vec3::new(0.17, 0.065, tz + 0.04),
            Vec3::new(0.13, 0.05, 0.04),
            CLOTH,
        ),
        (
            Vec3::new(0.17, -0.065, tz + 0.04),
            Vec3::new(0.13, 0.05, 0.04),
            CLOTH,
        ),
        (
            Vec3::new(0.32, 0.065, tz - 0.08),
            Vec3::new(0.035, 0.04, 0.11),
            SKIN,
        ),
        (
            Vec3::new(0.32, -0.065, tz - 0.08),
            Vec3::new(0.035, 0.04, 0.11),
            SKIN,
        ),
        (
            Vec3::new(0.05, 0.16, 0.0),
            Vec3::new(0.11, 0.035, 0.035),
            SKIN,
        ),
        (
            Vec3::new(0.05, -0.16, 0.0),
            Vec3::new(0.11, 0.035, 0.035),
            SKIN,
        ),
    ];
    for (offset, half, color) in shapes {
        let c = colliders.insert_with_parent(
            ColliderBuilder::cuboid(half.x, half.y, half.z)
                .translation(offset)
                .density(1000.0)
                .friction(1.0)
                .collision_groups(groups)
                .user_data(object_id::MARTA_BODY as u128),
            torso,
            bodies,
        );
        parts.push(Part {
            collider: c,
            half_extents: half,
            color,
        });
    }
    torso
}

/// The kinematic neck (yaw) and head (pitch) bodies at the start angles.
fn neck_and_head(
    physics: &mut Physics,
    torso_pose: &Pose,
    yaw0: f32,
    pitch0: f32,
    no_contacts: InteractionGroups,
) -> (RigidBodyHandle, RigidBodyHandle) {
    let (bodies, colliders) = (&mut physics.bodies, &mut physics.colliders);
    let (neck_pose, head_pose) = head_poses(torso_pose, yaw0, pitch0);
    let neck = bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(neck_pose));
    colliders.insert_with_parent(
        ColliderBuilder::ball(0.04)
            .translation(Vec3::new(0.0, 0.0, 0.02))
            .density(1000.0)
            .collision_groups(no_contacts),
        neck,
        bodies,
    );
    // The head's mass is centred on the pitch axis, so gravity puts no load on
    // the pitch motor. The head is not rendered: the camera is inside it.
    let head = bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(head_pose));
    colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.07, 0.07, 0.08)
            .density(300.0)
            .collision_groups(no_contacts),
        head,
        bodies,
    );
    (neck, head)
}
