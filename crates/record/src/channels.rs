//! The channels of a recording and how each one is made from what the actors
//! exchange: camera images, attention maps and the winner, the transforms, the scene
//! and the agent's step and episode. Every message is one of Foxglove's schemas or
//! one of [`proto`](crate::proto)'s.

use crate::proto::{AgentStep, Goal, RewardTerms};
use foxglove::schemas::{
    Color, CubePrimitive, FrameTransform, FrameTransforms, ImageAnnotations, Point2,
    PointsAnnotation, Pose as FoxPose, Quaternion, RawImage, SceneEntity, SceneUpdate,
    TextAnnotation, Timestamp, Vector3, points_annotation,
};
use marta_runtime::messages::{CELLS, Frame, Header, Salience, StepLog, salience_flags};
use marta_sim::math::{Pose, Rot3, Vec3};
use marta_sim::{SceneBox, object_id};
use marta_vocab::{Choice, Emphasis, EpisodeEnd, JointLimit, OptionalCode, Region, Term};

/// Colour image, `rgb8`.
pub const CAMERA_RGB: &str = "/camera/rgb";
/// Linear depth in metres, `32FC1`.
pub const CAMERA_DEPTH: &str = "/camera/depth";
/// Object ids, `16UC1`.
pub const CAMERA_IDS: &str = "/camera/ids";
/// Salience map L.
pub const SALIENCE: &str = "/attention/salience";
/// Combined feature map C.
pub const COMBINED: &str = "/attention/combined";
/// Attentional map M.
pub const ATTENTIONAL: &str = "/attention/attentional";
/// The winner cell and the fovea region, over the camera image.
pub const WINNER: &str = "/attention/winner";
/// world → torso → yaw → pitch → camera, and world → pioneer.
pub const TF: &str = "/tf";
/// Arena, blocks, Pioneer and Marta.
pub const SCENE: &str = "/scene";
/// [`AgentStep`] per step.
pub const AGENT_STEP: &str = "/agent/step";
/// [`AgentEpisode`](crate::proto::AgentEpisode) per episode.
pub const AGENT_EPISODE: &str = "/agent/episode";
/// The feature maps, `/attention/feature/<name>`: F_R, F_G, F_B, F_D and the
/// emphasised top-down map.
pub const FEATURES: [&str; 5] = [
    "/attention/feature/red",
    "/attention/feature/green",
    "/attention/feature/blue",
    "/attention/feature/depth",
    "/attention/feature/top_down",
];

/// Every channel, in the order a step writes them.
pub const CHANNELS: [&str; 16] = [
    CAMERA_RGB,
    CAMERA_DEPTH,
    CAMERA_IDS,
    SALIENCE,
    COMBINED,
    ATTENTIONAL,
    FEATURES[0],
    FEATURES[1],
    FEATURES[2],
    FEATURES[3],
    FEATURES[4],
    WINNER,
    TF,
    SCENE,
    AGENT_STEP,
    AGENT_EPISODE,
];

/// The frame of the camera images: the camera's optical frame (+z forward, +x right,
/// +y down), a child of `camera`.
pub const OPTICAL_FRAME: &str = "camera_optical";
/// The frame of the 16×16 maps (they are not placed in 3D).
pub const MAP_FRAME: &str = "attention";

/// The camera part of a [`Frame`], holding only the pixels in use.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameData {
    /// The frame's header.
    pub header: Header,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Neck yaw, radians.
    pub yaw: f32,
    /// Head pitch, radians.
    pub pitch: f32,
    /// Camera pose: x, y, z, then the quaternion x, y, z, w.
    pub camera: [f32; 7],
    /// Pioneer x, y, heading.
    pub pioneer: [f32; 3],
    /// Colour, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// Depth, metres.
    pub depth: Vec<f32>,
    /// Object ids.
    pub ids: Vec<u16>,
}

impl FrameData {
    /// Copies the used part of `f`.
    pub fn from_frame(f: &Frame) -> Self {
        let n = f.pixels().min(f.depth.len());
        Self {
            header: f.header,
            width: f.width,
            height: f.height,
            yaw: f.yaw,
            pitch: f.pitch,
            camera: f.camera,
            pioneer: f.pioneer,
            rgb: f.rgb[..3 * n].to_vec(),
            depth: f.depth[..n].to_vec(),
            ids: f.ids[..n].to_vec(),
        }
    }

    /// A whole [`Frame`] again (pixels past the image are zero).
    pub fn to_frame(&self) -> Box<Frame> {
        let mut f = <Frame as marta_runtime::Message>::boxed();
        f.header = self.header;
        (f.width, f.height) = (self.width, self.height);
        (f.yaw, f.pitch) = (self.yaw, self.pitch);
        (f.camera, f.pioneer) = (self.camera, self.pioneer);
        f.rgb[..self.rgb.len()].copy_from_slice(&self.rgb);
        f.depth[..self.depth.len()].copy_from_slice(&self.depth);
        f.ids[..self.ids.len()].copy_from_slice(&self.ids);
        f
    }

    /// The camera pose.
    pub fn camera_pose(&self) -> Pose {
        let c = self.camera;
        Pose::from_parts(
            Vec3::new(c[0], c[1], c[2]),
            Rot3::from_xyzw(c[3], c[4], c[5], c[6]),
        )
    }
}

/// One step as the recorder keeps it.
#[derive(Debug, Clone)]
pub struct StepData {
    /// Cognition's log of the step.
    pub log: StepLog,
    /// The frame it saw.
    pub frame: FrameData,
    /// Attention's maps of that frame.
    pub salience: Box<Salience>,
}

impl StepData {
    /// Copies a step's messages.
    pub fn new(log: &StepLog, frame: &Frame, salience: &Salience) -> Self {
        Self {
            log: *log,
            frame: FrameData::from_frame(frame),
            salience: Box::new(*salience),
        }
    }
}

/// Simulation time of a step: episode e begins at `e · (max_steps + 1)` steps, so the
/// clock of a run never goes back and episodes never overlap.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimClock {
    /// One agent step, nanoseconds.
    pub step_ns: u64,
    /// Steps reserved per episode.
    pub steps_per_episode: u64,
}

impl SimClock {
    /// The clock of steps of `step_seconds`, episodes of at most `max_steps` actions.
    pub fn new(step_seconds: f32, max_steps: u32) -> Self {
        Self {
            step_ns: (f64::from(step_seconds) * 1e9).round() as u64,
            steps_per_episode: u64::from(max_steps) + 1,
        }
    }

    /// Nanoseconds at (episode, step).
    pub fn at(&self, episode: u32, step: u32) -> u64 {
        (u64::from(episode) * self.steps_per_episode + u64::from(step)) * self.step_ns
    }
}

/// A Foxglove timestamp of `ns`.
pub fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn image(
    ns: u64,
    frame_id: &str,
    w: u32,
    h: u32,
    encoding: &str,
    bpp: u32,
    data: Vec<u8>,
) -> RawImage {
    RawImage {
        timestamp: Some(timestamp(ns)),
        frame_id: frame_id.into(),
        width: w,
        height: h,
        encoding: encoding.into(),
        step: w * bpp,
        data: data.into(),
    }
}

/// `/camera/rgb`.
pub fn camera_rgb(f: &FrameData, ns: u64) -> RawImage {
    image(
        ns,
        OPTICAL_FRAME,
        f.width,
        f.height,
        "rgb8",
        3,
        f.rgb.clone(),
    )
}

/// `/camera/depth`: metres, little-endian `f32`, `inf` where nothing was hit.
pub fn camera_depth(f: &FrameData, ns: u64) -> RawImage {
    let data = bytemuck::cast_slice(&f.depth).to_vec();
    image(ns, OPTICAL_FRAME, f.width, f.height, "32FC1", 4, data)
}

/// `/camera/ids`: little-endian `u16` object ids.
pub fn camera_ids(f: &FrameData, ns: u64) -> RawImage {
    let data = bytemuck::cast_slice(&f.ids).to_vec();
    image(ns, OPTICAL_FRAME, f.width, f.height, "16UC1", 2, data)
}

/// A 16×16 map as a `32FC1` image.
pub fn map(values: &[f32; CELLS], ns: u64) -> RawImage {
    let data = bytemuck::cast_slice(values).to_vec();
    image(ns, MAP_FRAME, 16, 16, "32FC1", 4, data)
}

/// The maps of a salience message, by channel: L, C, M, then the five feature maps.
pub fn maps(s: &Salience) -> [(&'static str, &[f32; CELLS]); 8] {
    [
        (SALIENCE, &s.salience),
        (COMBINED, &s.combined),
        (ATTENTIONAL, &s.attentional),
        (FEATURES[0], &s.bottom_up[0]),
        (FEATURES[1], &s.bottom_up[1]),
        (FEATURES[2], &s.bottom_up[2]),
        (FEATURES[3], &s.bottom_up[3]),
        (FEATURES[4], &s.top_down),
    ]
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

/// The outline of the grid cells rows `r0..=r1`, columns `c0..=c1` in image pixels.
fn cells_outline(f: &FrameData, (r0, r1): (usize, usize), (c0, c1): (usize, usize)) -> Vec<Point2> {
    let (cw, ch) = (f64::from(f.width) / 16.0, f64::from(f.height) / 16.0);
    let (x0, x1) = (c0 as f64 * cw, (c1 + 1) as f64 * cw);
    let (y0, y1) = (r0 as f64 * ch, (r1 + 1) as f64 * ch);
    [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        .into_iter()
        .map(|(x, y)| Point2 { x, y })
        .collect()
}

fn outline(ns: u64, points: Vec<Point2>, c: Color, thickness: f64) -> PointsAnnotation {
    PointsAnnotation {
        timestamp: Some(timestamp(ns)),
        r#type: points_annotation::Type::LineLoop as i32,
        points,
        outline_color: Some(c),
        thickness,
        ..Default::default()
    }
}

/// `/attention/winner`: the winner's cell (when there is one) and the fovea, the
/// region volition aims at, over the camera image.
pub fn winner(f: &FrameData, s: &Salience, log: &StepLog, ns: u64) -> ImageAnnotations {
    let mut a = ImageAnnotations {
        timestamp: Some(timestamp(ns)),
        ..Default::default()
    };
    if let Ok(region) = Region::try_from(log.goal_region) {
        let ((r0, r1), (c0, c1)) = region.bounds();
        let pts = cells_outline(f, (r0, r1), (c0, c1));
        a.points
            .push(outline(ns, pts, color(0.3, 0.8, 1.0, 0.8), 1.0));
    }
    if s.flags & salience_flags::WINNER != 0 {
        let (row, col) = ((s.winner_cell / 16) as usize, (s.winner_cell % 16) as usize);
        let pts = cells_outline(f, (row, row), (col, col));
        let top_down = s.flags & salience_flags::WINNER_TOP_DOWN != 0;
        let label = if top_down {
            "winner (top-down)"
        } else {
            "winner"
        };
        let position = Some(pts[3]);
        a.points
            .push(outline(ns, pts, color(1.0, 1.0, 1.0, 1.0), 2.0));
        a.texts.push(TextAnnotation {
            timestamp: Some(timestamp(ns)),
            position,
            text: label.into(),
            font_size: 10.0,
            text_color: Some(color(1.0, 1.0, 1.0, 1.0)),
            background_color: Some(color(0.0, 0.0, 0.0, 0.5)),
            ..Default::default()
        });
    }
    a
}

fn vector(v: Vec3) -> Vector3 {
    Vector3 {
        x: f64::from(v.x),
        y: f64::from(v.y),
        z: f64::from(v.z),
    }
}

fn quaternion(q: Rot3) -> Quaternion {
    Quaternion {
        x: f64::from(q.x),
        y: f64::from(q.y),
        z: f64::from(q.z),
        w: f64::from(q.w),
    }
}

fn transform(ns: u64, parent: &str, child: &str, p: Pose) -> FrameTransform {
    FrameTransform {
        timestamp: Some(timestamp(ns)),
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: Some(vector(p.translation)),
        rotation: Some(quaternion(p.rotation)),
    }
}

/// The optical frame in the camera frame: the camera looks along its +x.
fn optical() -> Pose {
    // Columns: the optical x (right), y (down) and z (forward) axes in camera axes.
    let m = marta_sim::glamx::Mat3::from_cols(-Vec3::Y, -Vec3::Z, Vec3::X);
    Pose::from_parts(Vec3::ZERO, Rot3::from_mat3(&m))
}

/// The Pioneer's pose from a frame.
pub fn pioneer_pose(f: &FrameData) -> Pose {
    let [x, y, heading] = f.pioneer;
    Pose::from_parts(Vec3::new(x, y, 0.0), Rot3::from_rotation_z(heading))
}

/// `/tf`: world → torso → yaw → pitch → camera → camera_optical, from the camera
/// pose and the joint angles; and world → pioneer.
pub fn transforms(f: &FrameData, ns: u64) -> FrameTransforms {
    let [yaw, pitch, camera] = marta_sim::head_chain(f.yaw, f.pitch);
    let torso = f.camera_pose() * (yaw * pitch * camera).inverse();
    FrameTransforms {
        transforms: vec![
            transform(ns, "world", "torso", torso),
            transform(ns, "torso", "yaw", yaw),
            transform(ns, "yaw", "pitch", pitch),
            transform(ns, "pitch", "camera", camera),
            transform(ns, "camera", OPTICAL_FRAME, optical()),
            transform(ns, "world", "pioneer", pioneer_pose(f)),
        ],
    }
}

/// What the scene holds that does not move: floor, walls, blocks and Marta's body,
/// with the Pioneer's size.
#[derive(Debug, Clone, Default)]
pub struct SceneStatics {
    /// Floor, walls, blocks and Marta's body, in the world frame.
    pub boxes: Vec<SceneBox>,
    /// The Pioneer's half extents.
    pub pioneer_half: Vec3,
}

fn cube(pose: Pose, half: Vec3, rgb: [f32; 3], alpha: f64) -> CubePrimitive {
    CubePrimitive {
        pose: Some(FoxPose {
            position: Some(vector(pose.translation)),
            orientation: Some(quaternion(pose.rotation)),
        }),
        size: Some(vector(half * 2.0)),
        color: Some(color(
            f64::from(rgb[0]),
            f64::from(rgb[1]),
            f64::from(rgb[2]),
            alpha,
        )),
    }
}

fn entity(ns: u64, frame_id: &str, id: String, cubes: Vec<CubePrimitive>) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(ns)),
        frame_id: frame_id.into(),
        id,
        frame_locked: true,
        cubes,
        ..Default::default()
    }
}

/// `/scene`: the arena (floor and walls), each block and screen (`screen-k`, stage
/// 4's world), the Pioneer (on its `/tf` frame) and Marta (her body, and her head on
/// the `pitch` frame).
pub fn scene(statics: &SceneStatics, ns: u64) -> SceneUpdate {
    let of = |pred: &dyn Fn(u16) -> bool, alpha: f64| -> Vec<CubePrimitive> {
        statics
            .boxes
            .iter()
            .filter(|b| pred(b.id))
            .map(|b| cube(b.pose, b.half_extents, b.color, alpha))
            .collect()
    };
    let arena = of(&|id| id == object_id::FLOOR || id == object_id::WALL, 0.6);
    let mut marta = of(&|id| id == object_id::MARTA_BODY, 1.0);
    let head = cube(
        Pose::IDENTITY,
        Vec3::new(0.07, 0.07, 0.07),
        [0.85, 0.65, 0.5],
        1.0,
    );
    let mut entities = vec![entity(ns, "world", "arena".into(), arena)];
    for b in statics
        .boxes
        .iter()
        .filter(|b| b.id >= object_id::BLOCK_BASE || object_id::is_screen(b.id))
    {
        let id = object_id::name(b.id).replace(' ', "-");
        entities.push(entity(
            ns,
            "world",
            id,
            vec![cube(b.pose, b.half_extents, b.color, 1.0)],
        ));
    }
    let pioneer_centre = Pose::from_translation(Vec3::new(0.0, 0.0, statics.pioneer_half.z));
    let pioneer = cube(
        pioneer_centre,
        statics.pioneer_half,
        [0.85, 0.08, 0.06],
        1.0,
    );
    entities.push(entity(ns, "pioneer", "pioneer".into(), vec![pioneer]));
    entities.push(entity(
        ns,
        "world",
        "marta".into(),
        std::mem::take(&mut marta),
    ));
    entities.push(entity(ns, "pitch", "marta-head".into(), vec![head]));
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

fn code_name<T: OptionalCode>(value: u32, name: fn(T) -> &'static str) -> String {
    T::from_code(value)
        .ok()
        .flatten()
        .map_or(String::new(), |v| name(v).to_string())
}

/// The step message's terms: each in its field of the term's name (a test checks that
/// the schema has one for every term).
fn reward_terms(terms: &marta_vocab::RewardTerms) -> RewardTerms {
    let mut m = RewardTerms::default();
    for t in Term::ALL {
        if let Some(f) = m.float_mut(t.name()) {
            *f = terms[t];
        }
    }
    m
}

/// `/agent/step` from cognition's log of stage `stage`.
pub fn agent_step(stage: u32, log: &StepLog) -> AgentStep {
    let actions = (log.actions as usize).min(log.q_values.len());
    let choice = code_name::<Choice>(log.choice, Choice::name);
    AgentStep {
        stage,
        episode: log.header.episode,
        step: log.header.step,
        action: log.action,
        choice: if choice.is_empty() {
            "none".into()
        } else {
            choice
        },
        reward: Some(reward_terms(&log.terms())),
        reward_total: log.reward_total(),
        epsilon: log.epsilon,
        curiosity: log.curiosity,
        state: log.state,
        new_row: log.new_row != 0,
        q_values: log.q_values[..actions].to_vec(),
        emphasis: {
            let e = code_name::<Emphasis>(log.emphasis, Emphasis::name);
            if e.is_empty() { "none".into() } else { e }
        },
        goal: Some(Goal {
            region: Region::try_from(log.goal_region).map_or(String::new(), |r| r.name().into()),
            distance: log.goal_distance,
            color: log.goal_color.to_vec(),
        }),
        end: code_name::<EpisodeEnd>(log.end, EpisodeEnd::name),
        limit: code_name::<JointLimit>(log.limit, JointLimit::name),
    }
}
