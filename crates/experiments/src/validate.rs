//! `marta validate`: the paper's eight validation experiments, measured from the gaze.
//!
//! Each experiment runs its episodes (100, at most 500 steps each) with the trained
//! memory in test mode (ε = 0, curiosity off, no learning, no stored rows), in
//! lockstep, on a scenario whose Pioneer start is jittered per episode from the
//! episode's seed. From the simulator's ground truth, which the agent never sees, it
//! measures per episode:
//!
//! - the **gaze error**, the angle between the camera's axis and the direction to the
//!   Pioneer's centre, and whether the Pioneer is **in the gaze cone** (the error
//!   within half the field of view);
//! - **on-target**, whether the winner's 16×16 cell lies on the Pioneer in the id mask;
//! - whether the Pioneer is **in the start view** (its bearing from Marta within half
//!   the field of view of the start pose, yaw 0), and the measures before and after it
//!   first left that view;
//! - **synchrony** (the share of judged steps whose actuator reward term is +1), the
//!   steps and the world's reward, and the share of steps on states the memory had
//!   never seen.
//!
//! Every experiment also runs the random policy, the still policy (always action 1, a
//! reference) and, where a scenario compares stages, the earlier stages' memories, on
//! the same scenario and episode seeds. A scenario file names its judged measures,
//! each with a threshold and its reason, written before any trained memory was
//! validated; a criterion holds when the mean lies on the expected side of its
//! threshold and every comparison it names has a 95% bootstrap interval of the paired
//! difference that excludes zero in the expected direction. An experiment is "as
//! expected" when all its criteria hold.

use crate::InputError;
use crate::bootstrap::{self, Interval};
use crate::config::{ConfigError, StageConfig};
use crate::viz::write_atomic;
use anyhow::{Context, Result};
use marta_cognition::memory::ProceduralMemory;
use marta_cognition::{ActionId, Mode};
use marta_runtime::messages::salience_flags;
use marta_sim::{InvalidValue, object_id};
use marta_vocab::Stage;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The distance from which the Pioneer counts as far, metres.
pub const FAR_METRES: f32 = 2.0;
/// The steps from the start within which attention should reach the Pioneer (1A).
pub const EARLY_STEPS: u32 = 20;
/// The seed of every bootstrap interval of a verdict.
const BOOTSTRAP_SEED: u64 = 0xB007_5712;

/// The Pioneer of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioPioneer {
    /// `[x, y, heading]`.
    pub start: [f32; 3],
    /// m/s (0: fixed).
    pub speed: f32,
    /// Per-episode jitter `[metres, degrees]` (`world.pioneer.jitter`).
    pub jitter: Option<[f32; 2]>,
}

/// A measure of one episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Actions taken.
    Steps,
    /// The world's reward: the actuator, top-down and penalty terms.
    Reward,
    /// Share of judged steps whose actuator term is +1.
    Synchrony,
    /// Share of steps on states the memory had never seen.
    Unseen,
    /// Share of steps with the winner on the Pioneer.
    OnTarget,
    /// 1 when the winner reached the Pioneer within the first 20 steps.
    Early,
    /// 1 when the winner switched at least once between the Pioneer and the body.
    Alternates,
    /// Switches of the winner between the Pioneer and Marta's body.
    Switches,
    /// Share of steps with the Pioneer in the gaze cone.
    InCone,
    /// 1 when the Pioneer came into the gaze cone at all.
    Found,
    /// Mean gaze error, degrees.
    GazeError,
    /// On-target share over the steps with the Pioneer in the start view.
    OnTargetInView,
    /// On-target share from the first step it was outside the start view.
    OnTargetAfterLeft,
    /// In-cone share from the first step it was outside the start view.
    Follow,
    /// In-cone share over the steps with the Pioneer in the start view.
    InConeInView,
    /// In-cone share over the steps with the Pioneer outside the start view.
    InConeOutside,
    /// On-target share over the steps with the Pioneer at least 2 m away.
    OnTargetFar,
    /// Yaw turned toward the side where the Pioneer left the start view, from then to
    /// the end of the episode, radians.
    TurnToward,
}

impl Measure {
    /// The name in scenario files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Steps => "steps",
            Self::Reward => "reward",
            Self::Synchrony => "synchrony",
            Self::Unseen => "unseen",
            Self::OnTarget => "on_target",
            Self::Early => "early",
            Self::Alternates => "alternates",
            Self::Switches => "switches",
            Self::InCone => "in_cone",
            Self::Found => "found",
            Self::GazeError => "gaze_error",
            Self::OnTargetInView => "on_target_in_view",
            Self::OnTargetAfterLeft => "on_target_after_left",
            Self::Follow => "follow",
            Self::InConeInView => "in_cone_in_view",
            Self::InConeOutside => "in_cone_outside",
            Self::OnTargetFar => "on_target_far",
            Self::TurnToward => "turn_toward",
        }
    }

    /// Its value in episode `e` (NaN where the episode gives it none).
    pub fn of(self, e: &Episode) -> f64 {
        match self {
            Self::Steps => e.steps,
            Self::Reward => e.reward,
            Self::Synchrony => e.synchrony,
            Self::Unseen => e.unseen,
            Self::OnTarget => e.on_target,
            Self::Early => e.early,
            Self::Alternates => e.alternates,
            Self::Switches => e.switches,
            Self::InCone => e.in_cone,
            Self::Found => e.found,
            Self::GazeError => e.gaze_error,
            Self::OnTargetInView => e.on_target_in_view,
            Self::OnTargetAfterLeft => e.on_target_after_left,
            Self::Follow => e.follow,
            Self::InConeInView => e.in_cone_in_view,
            Self::InConeOutside => e.in_cone_outside,
            Self::OnTargetFar => e.on_target_far,
            Self::TurnToward => e.turn_toward,
        }
    }
}

/// A baseline a criterion compares the learned memory with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// Uniformly random actions.
    Random,
    /// The stage-1 memory, grown to the stage's actions.
    Stage1,
    /// The stage-2 memory, grown to the stage's actions.
    Stage2,
}

impl Baseline {
    /// The policy it names.
    pub fn policy(self) -> Policy {
        match self {
            Self::Random => Policy::Random,
            Self::Stage1 => Policy::Earlier(Stage::One),
            Self::Stage2 => Policy::Earlier(Stage::Two),
        }
    }
}

/// One judged measure: its threshold, its comparisons and why the threshold is where
/// it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    /// The measure, as a mean over the episodes that give it a value.
    pub measure: Measure,
    /// Holds when the mean is at least this (and comparisons expect more).
    pub at_least: Option<f64>,
    /// Holds when the mean is at most this (and comparisons expect less).
    pub at_most: Option<f64>,
    /// Policies whose same measure, paired by episode seed, the learned memory must
    /// beat.
    #[serde(default)]
    pub against: Vec<Baseline>,
    /// Another measure of the same episodes the learned memory's must beat.
    pub versus: Option<Measure>,
    /// Why the threshold is where it is, in one line.
    pub reason: String,
}

impl Criterion {
    /// Whether the measure is expected high (`at_least`) rather than low.
    pub fn expects_more(&self) -> bool {
        self.at_most.is_none()
    }

    /// `≥ 0.5` or `≤ 0.3`.
    pub fn threshold(&self) -> String {
        match (self.at_least, self.at_most) {
            (Some(a), _) => format!("≥ {a}"),
            (None, Some(b)) => format!("≤ {b}"),
            _ => "—".into(),
        }
    }

    /// Whether `mean` lies on the expected side of the threshold.
    fn meets(&self, mean: f64) -> bool {
        self.at_least.is_none_or(|t| mean >= t) && self.at_most.is_none_or(|t| mean <= t)
    }
}

/// Who acts in a validation experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// The trained memory, in test mode.
    Learned,
    /// Uniformly random actions (a baseline).
    Random,
    /// Always action 1, stay (a reference, never a bar to beat).
    Still,
    /// An earlier stage's memory, grown to this stage's actions, in test mode.
    Earlier(Stage),
}

impl Policy {
    /// How tables name it.
    pub fn label(self) -> String {
        match self {
            Self::Learned => "learned".into(),
            Self::Random => "random".into(),
            Self::Still => "still (reference)".into(),
            Self::Earlier(s) => format!("stage {s} memory"),
        }
    }
}

/// One scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// `1A` … `3B`.
    pub experiment: String,
    /// The stage file, relative to the scenario file.
    pub stage: PathBuf,
    /// Test episodes (100 in the paper).
    pub episodes: u32,
    /// Steps per episode at most (500).
    pub max_steps: u32,
    /// The Pioneer.
    pub pioneer: ScenarioPioneer,
    /// The judged measures; the experiment is as expected when all hold.
    pub judge: Vec<Criterion>,
}

impl Scenario {
    /// Checks the keys the stage file does not: the episodes, the steps and each
    /// criterion (one threshold, finite; comparisons with earlier stages only).
    pub fn check(&self, stage: Stage) -> Result<(), InvalidValue> {
        if self.experiment.trim().is_empty() {
            return Err(InvalidValue::new("experiment", "must not be empty"));
        }
        if !(1..=100_000).contains(&self.episodes) {
            return Err(InvalidValue::new(
                "episodes",
                format!("{} must lie in 1..=100000", self.episodes),
            ));
        }
        if !(1..=100_000).contains(&self.max_steps) {
            return Err(InvalidValue::new(
                "max_steps",
                format!("{} must lie in 1..=100000", self.max_steps),
            ));
        }
        if self.judge.is_empty() {
            return Err(InvalidValue::new(
                "judge",
                "at least one judged measure is needed",
            ));
        }
        for (i, c) in self.judge.iter().enumerate() {
            let key = |k: &str| format!("judge[{i}].{k}");
            match (c.at_least, c.at_most) {
                (Some(_), Some(_)) | (None, None) => {
                    return Err(InvalidValue::new(
                        key("at_least"),
                        "give exactly one of at_least and at_most",
                    ));
                }
                (Some(t), None) | (None, Some(t)) if !t.is_finite() => {
                    let k = if c.at_least.is_some() {
                        "at_least"
                    } else {
                        "at_most"
                    };
                    return Err(InvalidValue::new(key(k), format!("{t} is not finite")));
                }
                _ => {}
            }
            if c.reason.trim().is_empty() {
                return Err(InvalidValue::new(
                    key("reason"),
                    "say in one line why the threshold is where it is",
                ));
            }
            if c.versus == Some(c.measure) {
                return Err(InvalidValue::new(
                    key("versus"),
                    "a measure cannot be compared with itself",
                ));
            }
            for b in &c.against {
                if let Policy::Earlier(s) = b.policy()
                    && s >= stage
                {
                    return Err(InvalidValue::new(
                        key("against"),
                        format!("the stage-{s} memory is not earlier than stage {stage}"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The measures of one episode (NaN where the episode gives a measure no value, as an
/// "after it left" share in an episode where it never left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// Actions taken.
    pub steps: f64,
    /// The world's reward (actuator, top-down, penalty).
    pub reward: f64,
    /// Share of judged steps whose actuator term is +1.
    pub synchrony: f64,
    /// Share of steps on states the memory had never seen.
    pub unseen: f64,
    /// Share of steps with the winner on the Pioneer.
    pub on_target: f64,
    /// 1 when the winner reached the Pioneer within the first 20 steps, else 0.
    pub early: f64,
    /// 1 when the winner switched between the Pioneer and the body, else 0.
    pub alternates: f64,
    /// Switches of the winner between the Pioneer and the body.
    pub switches: f64,
    /// Share of steps with the Pioneer in the gaze cone.
    pub in_cone: f64,
    /// 1 when the Pioneer came into the gaze cone, else 0.
    pub found: f64,
    /// Mean gaze error, degrees.
    pub gaze_error: f64,
    /// On-target share while in the start view.
    pub on_target_in_view: f64,
    /// On-target share after it first left the start view.
    pub on_target_after_left: f64,
    /// In-cone share after it first left the start view.
    pub follow: f64,
    /// In-cone share while in the start view.
    pub in_cone_in_view: f64,
    /// In-cone share while outside the start view.
    pub in_cone_outside: f64,
    /// On-target share while at least 2 m away.
    pub on_target_far: f64,
    /// Yaw turned toward where it left the start view, radians.
    pub turn_toward: f64,
}

impl Episode {
    /// An episode with no value for any measure (for building test cases).
    pub fn none() -> Self {
        let n = f64::NAN;
        Self {
            steps: n,
            reward: n,
            synchrony: n,
            unseen: n,
            on_target: n,
            early: n,
            alternates: n,
            switches: n,
            in_cone: n,
            found: n,
            gaze_error: n,
            on_target_in_view: n,
            on_target_after_left: n,
            follow: n,
            in_cone_in_view: n,
            in_cone_outside: n,
            on_target_far: n,
            turn_toward: n,
        }
    }
}

/// The direction of the camera's axis (its local +x) in the world, from a Frame's
/// camera pose `[x, y, z, qx, qy, qz, qw]`.
pub fn camera_axis(camera: &[f32; 7]) -> [f64; 3] {
    let [_, _, _, x, y, z, w] = camera.map(f64::from);
    let n = (x * x + y * y + z * z + w * w).sqrt().max(1e-12);
    let (x, y, z, w) = (x / n, y / n, z / n, w / n);
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + w * z),
        2.0 * (x * z - w * y),
    ]
}

/// The Pioneer's centre in the world, from a Frame's `[x, y, heading]`.
pub fn pioneer_centre(pioneer: &[f32; 3]) -> [f64; 3] {
    [
        f64::from(pioneer[0]),
        f64::from(pioneer[1]),
        f64::from(marta_sim::world::pioneer_half_extents().z),
    ]
}

/// The gaze error, radians: the angle between the camera's axis and the direction
/// from the camera to `target`.
pub fn gaze_error(camera: &[f32; 7], target: [f64; 3]) -> f64 {
    let a = camera_axis(camera);
    let d = [
        target[0] - f64::from(camera[0]),
        target[1] - f64::from(camera[1]),
        target[2] - f64::from(camera[2]),
    ];
    let dot = a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
    let cross = [
        a[1] * d[2] - a[2] * d[1],
        a[2] * d[0] - a[0] * d[2],
        a[0] * d[1] - a[1] * d[0],
    ];
    let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    sin.atan2(dot)
}

/// The Pioneer's bearing from the camera, radians (0 straight ahead of the start
/// pose, positive to the left), and its distance on the floor, metres.
pub fn bearing(camera: &[f32; 7], pioneer: &[f32; 3]) -> (f64, f64) {
    let dx = f64::from(pioneer[0] - camera[0]);
    let dy = f64::from(pioneer[1] - camera[1]);
    (dy.atan2(dx), dx.hypot(dy))
}

/// What the winner's cell holds in the id mask: the Pioneer, Marta's body (checked
/// in that order), or neither; `None` without a winner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cell {
    Pioneer,
    Body,
    Other,
}

fn winner_cell(
    frame: &marta_runtime::Frame,
    sal: &marta_runtime::Salience,
) -> Result<Option<Cell>, marta_runtime::MessageError> {
    frame.check_all()?;
    sal.check_all()?;
    if sal.flags & salience_flags::WINNER == 0 {
        return Ok(None);
    }
    let (w, h) = (frame.width as usize, frame.height as usize);
    let (kw, kh) = (w / 16, h / 16);
    let cell = sal.winner_cell as usize;
    let (r0, c0) = ((cell / 16) * kh, (cell % 16) * kw);
    let holds =
        |id: u16| (r0..r0 + kh).any(|y| frame.ids[y * w + c0..y * w + c0 + kw].contains(&id));
    Ok(Some(if holds(object_id::PIONEER) {
        Cell::Pioneer
    } else if holds(object_id::MARTA_BODY) {
        Cell::Body
    } else {
        Cell::Other
    }))
}

/// Whether the Pioneer is in view, and whether it is under the winner's cell: the
/// ground truth of a step, from the id mask. A frame or winner that does not fit its
/// buffers is an error, not a slice out of range.
pub fn ground_truth(
    frame: &marta_runtime::Frame,
    sal: &marta_runtime::Salience,
) -> Result<(bool, bool), marta_runtime::MessageError> {
    let cell = winner_cell(frame, sal)?;
    let seen = frame.ids[..frame.pixels()].contains(&object_id::PIONEER);
    Ok((seen, cell == Some(Cell::Pioneer)))
}

/// A count and the part of it that qualified.
#[derive(Debug, Clone, Copy, Default)]
struct Share {
    of: u32,
    hits: u32,
}

impl Share {
    fn add(&mut self, hit: bool) {
        self.of += 1;
        self.hits += u32::from(hit);
    }

    fn get(self) -> f64 {
        if self.of == 0 {
            f64::NAN
        } else {
            f64::from(self.hits) / f64::from(self.of)
        }
    }
}

/// Accumulates one episode's measures, step by step.
#[derive(Debug, Clone)]
struct Tracker {
    half_fov: f64,
    steps: u32,
    reward: f64,
    synchrony: Share,
    unseen: Share,
    on_target: Share,
    early: bool,
    last_cell: Option<Cell>,
    switches: u32,
    in_cone: Share,
    gaze_sum: f64,
    on_in_view: Share,
    on_after: Share,
    follow: Share,
    cone_in_view: Share,
    cone_outside: Share,
    on_far: Share,
    /// The yaw when the Pioneer first left the start view, and the side (±1) it left.
    left: Option<(f64, f64)>,
    yaw: f64,
}

impl Tracker {
    /// `half_fov`: half the camera's field of view, radians.
    fn new(half_fov: f64) -> Self {
        Self {
            half_fov,
            steps: 0,
            reward: 0.0,
            synchrony: Share::default(),
            unseen: Share::default(),
            on_target: Share::default(),
            early: false,
            last_cell: None,
            switches: 0,
            in_cone: Share::default(),
            gaze_sum: 0.0,
            on_in_view: Share::default(),
            on_after: Share::default(),
            follow: Share::default(),
            cone_in_view: Share::default(),
            cone_outside: Share::default(),
            on_far: Share::default(),
            left: None,
            yaw: 0.0,
        }
    }

    /// A judgement of the last action (every step; none before the first action at
    /// step 0): its actuator, top-down and penalty terms.
    fn judged(&mut self, step: u32, actuator: f32, top_down: f32, penalty: f32) {
        self.reward += f64::from(actuator + top_down + penalty);
        if step > 0 {
            self.synchrony.add(actuator >= 1.0);
        }
    }

    /// A step at which an action is taken, seen in `frame` with `sal`; `unseen`:
    /// whether the memory had no row for the state (`None` for a policy without one).
    fn act(
        &mut self,
        frame: &marta_runtime::Frame,
        sal: &marta_runtime::Salience,
        unseen: Option<bool>,
    ) -> Result<(), marta_runtime::MessageError> {
        let cell = winner_cell(frame, sal)?;
        let on = cell == Some(Cell::Pioneer);
        let error = gaze_error(&frame.camera, pioneer_centre(&frame.pioneer));
        let cone = error <= self.half_fov;
        let (bearing, distance) = bearing(&frame.camera, &frame.pioneer);
        let in_view = bearing.abs() <= self.half_fov;
        self.yaw = f64::from(frame.yaw);
        if !in_view && self.left.is_none() {
            self.left = Some((self.yaw, bearing.signum()));
        }
        if let Some(u) = unseen {
            self.unseen.add(u);
        }
        self.on_target.add(on);
        self.early |= on && self.steps < EARLY_STEPS;
        if let Some(c @ (Cell::Pioneer | Cell::Body)) = cell {
            if self.last_cell.is_some_and(|l| l != c) {
                self.switches += 1;
            }
            self.last_cell = Some(c);
        }
        self.in_cone.add(cone);
        self.gaze_sum += error.to_degrees();
        if in_view {
            self.on_in_view.add(on);
            self.cone_in_view.add(cone);
        } else {
            self.cone_outside.add(cone);
        }
        if self.left.is_some() {
            self.on_after.add(on);
            self.follow.add(cone);
        }
        if distance >= f64::from(FAR_METRES) {
            self.on_far.add(on);
        }
        self.steps += 1;
        Ok(())
    }

    fn finish(&self) -> Episode {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let steps = f64::from(self.steps);
        Episode {
            steps,
            reward: self.reward,
            synchrony: self.synchrony.get(),
            unseen: self.unseen.get(),
            on_target: self.on_target.get(),
            early: flag(self.early),
            alternates: flag(self.switches > 0),
            switches: f64::from(self.switches),
            in_cone: self.in_cone.get(),
            found: flag(self.in_cone.hits > 0),
            gaze_error: if self.steps == 0 {
                f64::NAN
            } else {
                self.gaze_sum / steps
            },
            on_target_in_view: self.on_in_view.get(),
            on_target_after_left: self.on_after.get(),
            follow: self.follow.get(),
            in_cone_in_view: self.cone_in_view.get(),
            in_cone_outside: self.cone_outside.get(),
            on_target_far: self.on_far.get(),
            turn_toward: self
                .left
                .map_or(f64::NAN, |(yaw, side)| (self.yaw - yaw) * side),
        }
    }
}

/// The episodes one policy ran on an experiment.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Who acted.
    pub policy: Policy,
    /// One entry per episode, in episode order (paired by episode seed across
    /// policies).
    pub episodes: Vec<Episode>,
}

impl Sample {
    /// The values of `m`, one per episode (NaN where an episode gives none).
    pub fn values(&self, m: Measure) -> Vec<f64> {
        self.episodes.iter().map(|e| m.of(e)).collect()
    }

    /// The mean of `m` over the episodes that give it a value, with its interval.
    pub fn mean(&self, m: Measure) -> Option<Interval> {
        let xs: Vec<f64> = self.values(m).into_iter().filter(|x| !x.is_nan()).collect();
        bootstrap::mean(&xs, BOOTSTRAP_SEED)
    }
}

/// The paired difference `a − b` over the episodes where both have a value.
fn paired(a: &[f64], b: &[f64]) -> Option<Interval> {
    if a.len() != b.len() {
        return None;
    }
    let (x, y): (Vec<f64>, Vec<f64>) = a
        .iter()
        .zip(b)
        .filter(|(x, y)| !x.is_nan() && !y.is_nan())
        .map(|(x, y)| (*x, *y))
        .unzip();
    bootstrap::paired(&x, &y, BOOTSTRAP_SEED)
}

/// One comparison of a criterion: the learned memory's measure minus a baseline's
/// (or minus another measure of its own episodes).
#[derive(Debug, Clone)]
pub struct Comparison {
    /// What it is compared with: `random`, `stage 1 memory`, or a measure's name.
    pub against: String,
    /// The paired difference with its interval (`None`: nothing to compare with).
    pub difference: Option<Interval>,
    /// Whether the interval excludes zero in the expected direction.
    pub holds: bool,
}

/// One criterion, judged.
#[derive(Debug, Clone)]
pub struct Check {
    /// The criterion from the scenario file.
    pub criterion: Criterion,
    /// The learned memory's mean with its interval.
    pub learned: Option<Interval>,
    /// Its comparisons.
    pub comparisons: Vec<Comparison>,
    /// Whether the mean is on the expected side and every comparison holds.
    pub holds: bool,
}

impl Check {
    /// Judges `c` on the learned sample against the other samples.
    pub fn judge(c: &Criterion, learned: &Sample, others: &[Sample]) -> Self {
        let mean = learned.mean(c.measure);
        let own = learned.values(c.measure);
        let expected = |d: &Interval| {
            if c.expects_more() {
                d.above_zero()
            } else {
                d.below_zero()
            }
        };
        let mut comparisons = Vec::new();
        for b in &c.against {
            let p = b.policy();
            let difference = others
                .iter()
                .find(|s| s.policy == p)
                .and_then(|s| paired(&own, &s.values(c.measure)));
            comparisons.push(Comparison {
                against: p.label(),
                difference,
                holds: difference.as_ref().is_some_and(expected),
            });
        }
        if let Some(v) = c.versus {
            let difference = paired(&own, &learned.values(v));
            comparisons.push(Comparison {
                against: v.name().into(),
                difference,
                holds: difference.as_ref().is_some_and(expected),
            });
        }
        let holds = mean.is_some_and(|m| c.meets(m.mean)) && comparisons.iter().all(|k| k.holds);
        Self {
            criterion: c.clone(),
            learned: mean,
            comparisons,
            holds,
        }
    }
}

/// One experiment's outcome.
#[derive(Debug, Clone)]
pub struct Verdict {
    /// The scenario.
    pub scenario: Scenario,
    /// The learned memory's episodes.
    pub learned: Sample,
    /// The baselines' and the reference's episodes (random, still, earlier stages).
    pub others: Vec<Sample>,
    /// Each criterion, judged.
    pub checks: Vec<Check>,
    /// As expected: every criterion holds.
    pub pass: bool,
}

impl Verdict {
    /// Judges every criterion of `scenario` on the samples.
    pub fn judge(scenario: Scenario, learned: Sample, others: Vec<Sample>) -> Self {
        let checks: Vec<Check> = scenario
            .judge
            .iter()
            .map(|c| Check::judge(c, &learned, &others))
            .collect();
        let pass = !checks.is_empty() && checks.iter().all(|c| c.holds);
        Self {
            scenario,
            learned,
            others,
            checks,
            pass,
        }
    }

    /// The sample of `policy`, if it ran.
    pub fn sample(&self, policy: Policy) -> Option<&Sample> {
        std::iter::once(&self.learned)
            .chain(&self.others)
            .find(|s| s.policy == policy)
    }
}

/// A scenario file and its stage, from `base` (a trained run's own stage file, so that
/// its settings carry over) or else from the file the scenario names.
fn load_scenario(path: &Path, base: Option<&Path>) -> Result<(Scenario, StageConfig), ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let s: Scenario = toml::from_str(&text).map_err(|e| ConfigError::Parse {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    })?;
    let named = path.parent().unwrap_or(Path::new(".")).join(&s.stage);
    let mut stage = StageConfig::load(base.unwrap_or(&named))?;
    if base.is_some() {
        let wanted = StageConfig::load(&named)?.stage;
        if stage.stage != wanted {
            return Err(ConfigError::Invalid {
                path: path.to_path_buf(),
                reason: InvalidValue::new(
                    "stage",
                    format!(
                        "the run's file is stage {}, the scenario stage {wanted}",
                        stage.stage
                    ),
                ),
            });
        }
    }
    s.check(stage.stage)
        .map_err(|reason| ConfigError::Invalid {
            path: path.to_path_buf(),
            reason,
        })?;
    stage.world.pioneer.start = Some(s.pioneer.start);
    stage.world.pioneer.speed = s.pioneer.speed;
    stage.world.pioneer.jitter = s.pioneer.jitter;
    stage.cognition.max_steps = s.max_steps;
    stage.training.episodes = s.episodes;
    // A scenario's own keys are named as the scenario names them.
    stage.validate().map_err(|reason| ConfigError::Invalid {
        path: path.to_path_buf(),
        reason: scenario_key(reason),
    })?;
    Ok((s, stage))
}

/// A stage key that the scenario sets, renamed to the scenario's key
/// (`world.pioneer.jitter[1]` → `pioneer.jitter[1]`).
fn scenario_key(mut e: InvalidValue) -> InvalidValue {
    for (stage, own) in [
        ("world.pioneer.start", "pioneer.start"),
        ("world.pioneer.speed", "pioneer.speed"),
        ("world.pioneer.jitter", "pioneer.jitter"),
        ("cognition.max_steps", "max_steps"),
    ] {
        if let Some(rest) = e.key.strip_prefix(stage) {
            e.key = format!("{own}{rest}");
        }
    }
    e
}

/// Reads and checks a scenario file and the stage file it names.
pub fn check_scenario(path: &Path) -> Result<Scenario, ConfigError> {
    load_scenario(path, None).map(|(s, _)| s)
}

/// The memory to test for `stage`, from a run folder (a curriculum's or a stage's) or
/// a memory file.
pub fn memory_for(source: &Path, stage: Stage) -> Result<Option<PathBuf>> {
    if source.is_file() {
        let m = ProceduralMemory::load(source).map_err(|e| InputError(e.to_string()))?;
        return Ok((m.stage() == stage).then(|| source.to_path_buf()));
    }
    if !source.is_dir() {
        return Err(InputError(format!(
            "{}: neither a run folder nor a memory file",
            source.display()
        ))
        .into());
    }
    let name = format!("stage{stage}.qmem");
    let candidates = [
        source
            .join(if stage == Stage::One {
                "stage1".into()
            } else {
                format!("reuse-stage{stage}")
            })
            .join(&name),
        source.join(&name),
    ];
    Ok(candidates.into_iter().find(|p| p.exists()))
}

/// The stage's configuration as validation runs it: the seed of the run, mixed, so that
/// the episodes are not the training episodes, and the same for every policy.
fn validation_config(stage: &StageConfig) -> StageConfig {
    let mut cfg = stage.clone();
    cfg.training.seed ^= 0xA11D;
    cfg
}

/// Half the field of view of `cfg`'s camera, radians (the smaller of the two axes).
pub fn half_fov(cfg: &StageConfig) -> f64 {
    let vertical = f64::from(cfg.camera.fov_deg).to_radians();
    let aspect = f64::from(cfg.camera.width) / f64::from(cfg.camera.height);
    let horizontal = 2.0 * ((vertical / 2.0).tan() * aspect).atan();
    vertical.min(horizontal) / 2.0
}

/// Runs `scenario`'s episodes with `policy` (`memory` for the learned and earlier
/// memories, in test mode).
pub fn run_policy(
    scenario: &Scenario,
    stage: &StageConfig,
    policy: Policy,
    memory: Option<&Path>,
) -> Result<Sample> {
    let cfg = validation_config(stage);
    let half = half_fov(&cfg);
    let mut episodes = Vec::with_capacity(scenario.episodes as usize);
    if policy == Policy::Still {
        let mut env = crate::env::Env::new(&cfg)?;
        for episode in 1..=scenario.episodes {
            let mut t = Tracker::new(half);
            let mut j = env.reset(Some(episode))?;
            loop {
                t.judged(j.step, j.terms.actuator, j.terms.top_down, j.terms.penalty);
                if j.end.is_some() {
                    break;
                }
                t.act(env.frame(), env.salience(), None)?;
                j = env.step(ActionId::STAY)?;
            }
            episodes.push(t.finish());
        }
        return Ok(Sample { policy, episodes });
    }
    let (m, mode) = match (policy, memory) {
        (Policy::Random, _) => (
            ProceduralMemory::new(cfg.stage, cfg.stage.actions()),
            Mode::Random,
        ),
        (_, Some(p)) => (
            ProceduralMemory::load_for_stage(p, cfg.stage)
                .map_err(|e| InputError(e.to_string()))?,
            Mode::Test,
        ),
        (_, None) => {
            return Err(InputError(format!("{}: no memory to test", policy.label())).into());
        }
    };
    let mut lockstep = crate::train::inproc_agent(&cfg, m, mode)?;
    for episode in 1..=scenario.episodes {
        let mut t = Tracker::new(half);
        let mut bad = None;
        let seed = crate::train::world_seed(&cfg, episode);
        lockstep.run_episode(episode, seed, |log, frame, sal| {
            if bad.is_some() {
                return;
            }
            let r = log.terms();
            t.judged(log.header.step, r.actuator, r.top_down, r.penalty);
            if log.end == 0
                && let Err(e) = t.act(frame, sal, Some(log.new_row != 0))
            {
                bad = Some(e);
            }
        })?;
        if let Some(e) = bad {
            return Err(e.into());
        }
        episodes.push(t.finish());
    }
    Ok(Sample { policy, episodes })
}

/// Runs one experiment: the learned memory, the random policy, the still reference
/// and the earlier memories its criteria name (found in `source`, a run folder).
pub fn run_experiment(
    scenario: Scenario,
    stage: &StageConfig,
    memory: &Path,
    source: &Path,
) -> Result<Verdict> {
    let learned = run_policy(&scenario, stage, Policy::Learned, Some(memory))?;
    let mut others = vec![
        run_policy(&scenario, stage, Policy::Random, None)?,
        run_policy(&scenario, stage, Policy::Still, None)?,
    ];
    let mut earlier: Vec<Stage> = scenario
        .judge
        .iter()
        .flat_map(|c| &c.against)
        .filter_map(|b| match b.policy() {
            Policy::Earlier(s) => Some(s),
            _ => None,
        })
        .collect();
    earlier.sort();
    earlier.dedup();
    for s in earlier {
        match memory_for(source, s)? {
            Some(p) => others.push(run_policy(&scenario, stage, Policy::Earlier(s), Some(&p))?),
            None => tracing::warn!(
                experiment = %scenario.experiment,
                stage = s.number(),
                "no memory of this earlier stage to compare with; its comparison fails"
            ),
        }
    }
    Ok(Verdict::judge(scenario, learned, others))
}

/// Runs the experiments in `dir` whose names match `which` (`all` or e.g. `1A`).
pub fn run(source: &Path, dir: &Path, which: &str, episodes: Option<u32>) -> Result<Vec<Verdict>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read the scenario folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    if episodes == Some(0) {
        return Err(InputError("--episodes 0: use at least 1".into()).into());
    }
    let mut verdicts = Vec::new();
    let mut matched = false;
    for f in files {
        let (scenario, named) = load_scenario(&f, None)?;
        if which != "all" && !scenario.experiment.eq_ignore_ascii_case(which) {
            continue;
        }
        matched = true;
        let Some(memory) = memory_for(source, named.stage)? else {
            tracing::warn!(experiment = %scenario.experiment, stage = named.stage.number(), "no memory for this stage; skipped");
            continue;
        };
        // A run folder's memory is tested under the settings it was trained with.
        let own = memory
            .parent()
            .map(|d| d.join("config.toml"))
            .filter(|p| source.is_dir() && p.exists());
        let (mut scenario, mut stage) = load_scenario(&f, own.as_deref())?;
        // Rendered on the backend that trained the memory (refused for another).
        if let Some(run) = memory.parent() {
            crate::run::pin_to_stored(&mut stage, run)?;
        }
        if let Some(e) = episodes {
            scenario.episodes = e;
            stage.training.episodes = e;
        }
        let v = run_experiment(scenario, &stage, &memory, source)?;
        tracing::info!(experiment = %v.scenario.experiment, pass = v.pass, "validated");
        verdicts.push(v);
    }
    if !matched {
        return Err(InputError(format!("no experiment `{which}` in {}", dir.display())).into());
    }
    Ok(verdicts)
}

/// A number with three decimals (one from 10 up), or a dash when it has no value.
fn num(x: f64) -> String {
    if x.is_nan() {
        "—".to_string()
    } else if x.abs() >= 10.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.3}")
    }
}

/// A mean with its interval, `0.620 [0.520, 0.710]`.
fn with_interval(i: Option<Interval>) -> String {
    i.map_or("—".into(), |i| {
        format!("{} [{}, {}]", num(i.mean), num(i.low), num(i.high))
    })
}

/// The mean of `m` over a sample, or a dash.
fn mean_of(s: Option<&Sample>, m: Measure) -> String {
    num(s.and_then(|s| s.mean(m)).map_or(f64::NAN, |i| i.mean))
}

/// The comparisons of a check, `vs random −0.12 [−0.20, −0.05] ✓`.
fn comparisons(c: &Check) -> String {
    if c.comparisons.is_empty() {
        return "—".into();
    }
    c.comparisons
        .iter()
        .map(|k| {
            format!(
                "vs {}: {} {}",
                k.against,
                k.difference.map_or("— (not run)".into(), |d| d.show(3)),
                if k.holds { "✓" } else { "✗" }
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn verdict_word(pass: bool) -> &'static str {
    if pass {
        "**as expected**"
    } else {
        "not as expected"
    }
}

/// The verdicts as Markdown: one row per judged measure (the learned memory's mean and
/// interval, the threshold, the baselines, the still reference, the unseen share and
/// the paired differences), then every policy's measures, then the thresholds' reasons.
pub fn table(verdicts: &[Verdict]) -> String {
    let mut s = String::from(
        "| exp | judged on | threshold | learned [95%] | random | stage 1 memory | stage 2 memory | still (reference) | unseen | difference [95%] | holds | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for v in verdicts {
        let unseen = mean_of(Some(&v.learned), Measure::Unseen);
        for c in &v.checks {
            let m = c.criterion.measure;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                v.scenario.experiment,
                m.name(),
                c.criterion.threshold(),
                with_interval(c.learned),
                mean_of(v.sample(Policy::Random), m),
                mean_of(v.sample(Policy::Earlier(Stage::One)), m),
                mean_of(v.sample(Policy::Earlier(Stage::Two)), m),
                mean_of(v.sample(Policy::Still), m),
                unseen,
                comparisons(c),
                if c.holds { "✓" } else { "✗" },
                verdict_word(v.pass),
            );
        }
    }
    s += "\nMeans over episodes, per policy (the still policy is a reference, never a bar to beat):\n\n| exp | policy | episodes | steps | reward | synchrony | gaze error (°) | in cone | on-target | unseen |\n|---|---|---|---|---|---|---|---|---|---|\n";
    for v in verdicts {
        for sample in std::iter::once(&v.learned).chain(&v.others) {
            let _ = write!(
                s,
                "| {} | {} | {} |",
                v.scenario.experiment,
                sample.policy.label(),
                sample.episodes.len()
            );
            for m in [
                Measure::Steps,
                Measure::Reward,
                Measure::Synchrony,
                Measure::GazeError,
                Measure::InCone,
                Measure::OnTarget,
                Measure::Unseen,
            ] {
                let _ = write!(s, " {} |", mean_of(Some(sample), m));
            }
            s.push('\n');
        }
    }
    s += "\nThresholds, written before any trained memory was validated:\n\n";
    for v in verdicts {
        for c in &v.scenario.judge {
            let _ = writeln!(
                s,
                "- {} `{}` {}: {}",
                v.scenario.experiment,
                c.measure.name(),
                c.threshold(),
                c.reason
            );
        }
    }
    s
}

/// One verdict as a row of `validation.csv`, for the study to read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerdictRow {
    /// `1A` … `3B`.
    pub experiment: String,
    /// The judged measures with their thresholds, `early ≥ 0.5; alternates ≥ 0.5`.
    pub judged: String,
    /// The first judged measure's mean with the learned memory.
    pub learned: f64,
    /// With the random policy.
    pub random: f64,
    /// With the still policy (a reference).
    pub still: f64,
    /// The learned memory's share of steps on states it had never seen.
    pub unseen: f64,
    /// Every comparison with its paired interval.
    pub difference: String,
    /// As expected.
    pub pass: bool,
}

impl From<&Verdict> for VerdictRow {
    fn from(v: &Verdict) -> Self {
        let first = v.scenario.judge.first().map(|c| c.measure);
        let of = |p: Policy| {
            first
                .and_then(|m| v.sample(p).and_then(|s| s.mean(m)))
                .map_or(f64::NAN, |i| i.mean)
        };
        Self {
            experiment: v.scenario.experiment.clone(),
            judged: v
                .scenario
                .judge
                .iter()
                .map(|c| format!("{} {}", c.measure.name(), c.threshold()))
                .collect::<Vec<_>>()
                .join("; "),
            learned: of(Policy::Learned),
            random: of(Policy::Random),
            still: of(Policy::Still),
            unseen: v.learned.mean(Measure::Unseen).map_or(f64::NAN, |i| i.mean),
            difference: v
                .checks
                .iter()
                .filter(|c| !c.comparisons.is_empty())
                .map(|c| format!("{}: {}", c.criterion.measure.name(), comparisons(c)))
                .collect::<Vec<_>>()
                .join(" | "),
            pass: v.pass,
        }
    }
}

/// Where `marta validate <source>` writes its table, after locking the run folder
/// and checking that no table is there already (with `force`, an old one is moved to
/// `.old-<time>`): `<run>/validation.md`, or `<memory>.validation.md` beside a memory
/// file.
pub fn claim_table(
    source: &Path,
    force: bool,
) -> Result<(PathBuf, Option<crate::folder::FolderLock>)> {
    let (target, lock) = if source.is_dir() {
        (
            source.join("validation.md"),
            Some(crate::folder::lock(source)?),
        )
    } else {
        (source.with_extension("validation.md"), None)
    };
    for f in [target.clone(), target.with_extension("csv")] {
        if !f.exists() {
            continue;
        }
        if !force {
            return Err(InputError(format!(
                "{} exists; --force replaces it (the old one is kept as .old-<time>)",
                f.display()
            ))
            .into());
        }
        crate::folder::set_aside(&f)?;
    }
    Ok((target, lock))
}

/// Writes `validation.md` at `path` and `validation.csv` beside it.
pub fn write_table(path: &Path, verdicts: &[Verdict]) -> Result<()> {
    write_atomic(
        path,
        format!("# Validation\n\n{}", table(verdicts)).as_bytes(),
    )?;
    let mut w = csv::Writer::from_writer(Vec::new());
    for v in verdicts {
        w.serialize(VerdictRow::from(v))?;
    }
    write_atomic(&path.with_extension("csv"), &w.into_inner()?)
}

/// Reads a `validation.csv`.
pub fn read_rows(path: &Path) -> Result<Vec<VerdictRow>> {
    let mut r =
        csv::Reader::from_path(path).map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    r.deserialize()
        .map(|row| row.map_err(|e| InputError(format!("{}: {e}", path.display())).into()))
        .collect()
}

/// A validation as `marta validate` and `marta.validate` ask for it.
#[derive(Debug, Clone)]
pub struct ValidateRequest {
    /// A run folder or a memory file.
    pub source: PathBuf,
    /// Which experiment: `1A` … `3B`, or `all`.
    pub experiment: String,
    /// The scenario folder.
    pub scenarios: PathBuf,
    /// Overrides the episodes per experiment.
    pub episodes: Option<u32>,
    /// Replace an existing table (the old one is moved aside).
    pub force: bool,
}

impl ValidateRequest {
    /// Runs the experiments and writes the table; returns where, and the verdicts.
    pub fn run(&self) -> Result<(PathBuf, Vec<Verdict>)> {
        let (target, _lock) = claim_table(&self.source, self.force)?;
        let verdicts = run(
            &self.source,
            &self.scenarios,
            &self.experiment,
            self.episodes,
        )?;
        write_table(&target, &verdicts)?;
        Ok((target, verdicts))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn criterion(at_least: Option<f64>, at_most: Option<f64>, against: Vec<Baseline>) -> Criterion {
        Criterion {
            measure: Measure::OnTarget,
            at_least,
            at_most,
            against,
            versus: None,
            reason: "a test".into(),
        }
    }

    /// A sample whose on-target values are `centre` ± a fixed spread, paired by index.
    fn sample(policy: Policy, centre: f64) -> Sample {
        let episodes = (0..40)
            .map(|i| Episode {
                on_target: centre + 0.05 * f64::from((i % 5) as u8) - 0.1,
                on_target_after_left: 0.1,
                ..Episode::none()
            })
            .collect();
        Sample { policy, episodes }
    }

    fn holds(c: &Criterion, learned: f64, random: f64) -> bool {
        Check::judge(
            c,
            &sample(Policy::Learned, learned),
            &[sample(Policy::Random, random)],
        )
        .holds
    }

    #[test]
    fn a_criterion_needs_its_threshold_and_an_interval_clear_of_zero() {
        let c = criterion(Some(0.3), None, vec![Baseline::Random]);
        assert!(holds(&c, 0.5, 0.2));
        assert!(!holds(&c, 0.5, 0.5), "no difference from the random policy");
        assert!(!holds(&c, 0.25, 0.0), "under the threshold");
        let check = Check::judge(
            &c,
            &sample(Policy::Learned, 0.5),
            &[sample(Policy::Random, 0.2)],
        );
        let d = check.comparisons[0].difference.unwrap();
        assert!((d.mean - 0.3).abs() < 1e-9 && d.low > 0.0, "{d:?}");
        // Without the baseline's episodes the comparison cannot hold.
        assert!(!Check::judge(&c, &sample(Policy::Learned, 0.5), &[]).holds);
        // A threshold alone is judged on the mean.
        let alone = criterion(Some(0.3), None, vec![]);
        assert!(Check::judge(&alone, &sample(Policy::Learned, 0.35), &[]).holds);
        assert!(!Check::judge(&alone, &sample(Policy::Learned, 0.29), &[]).holds);
    }

    #[test]
    fn an_at_most_criterion_expects_less_than_its_baseline() {
        let c = criterion(None, Some(0.3), vec![Baseline::Random]);
        assert!(holds(&c, 0.1, 0.4));
        assert!(!holds(&c, 0.1, 0.1), "the random policy follows as little");
        assert!(!holds(&c, 0.35, 0.9), "over the threshold");
    }

    #[test]
    fn a_versus_criterion_pairs_two_measures_of_the_same_episodes_and_skips_gaps() {
        let mut c = criterion(Some(0.2), None, vec![]);
        c.versus = Some(Measure::OnTargetAfterLeft);
        let mut learned = sample(Policy::Learned, 0.5);
        // Episodes where the Pioneer never left give no pair and are left out.
        learned.episodes[0].on_target_after_left = f64::NAN;
        let check = Check::judge(&c, &learned, &[]);
        assert!(check.holds, "{check:?}");
        assert_eq!(check.comparisons[0].against, "on_target_after_left");
        learned
            .episodes
            .iter_mut()
            .for_each(|e| e.on_target_after_left = 0.9);
        assert!(!Check::judge(&c, &learned, &[]).holds);
    }

    #[test]
    fn an_experiment_is_as_expected_only_when_every_criterion_holds() {
        let mut scenario = Scenario {
            experiment: "X".into(),
            stage: "s.toml".into(),
            episodes: 40,
            max_steps: 10,
            pioneer: ScenarioPioneer {
                start: [0.0; 3],
                speed: 0.0,
                jitter: None,
            },
            judge: vec![criterion(Some(0.3), None, vec![Baseline::Random])],
        };
        let others = || vec![sample(Policy::Random, 0.2), sample(Policy::Still, 0.0)];
        let v = Verdict::judge(scenario.clone(), sample(Policy::Learned, 0.5), others());
        assert!(v.pass);
        let row = VerdictRow::from(&v);
        assert!((row.learned - 0.5).abs() < 1e-9 && (row.random - 0.2).abs() < 1e-9);
        assert!(row.still.abs() < 1e-9, "{row:?}");
        scenario
            .judge
            .push(criterion(Some(0.3), None, vec![Baseline::Stage1]));
        let v = Verdict::judge(scenario, sample(Policy::Learned, 0.5), others());
        assert!(!v.pass, "the stage-1 memory did not run");
        let t = table(&[v]);
        for column in [
            "judged on",
            "threshold",
            "random",
            "stage 1 memory",
            "still (reference)",
            "unseen",
            "difference [95%]",
            "verdict",
        ] {
            assert!(t.contains(column), "{column}: {t}");
        }
    }

    /// A camera pose `[x, y, z, quaternion]` at `z` with yaw (about z, left) and pitch
    /// (about y, down).
    fn camera(z: f32, yaw: f32, pitch: f32) -> [f32; 7] {
        let (sy, cy) = (yaw / 2.0).sin_cos();
        let (sp, cp) = (pitch / 2.0).sin_cos();
        // q = q_yaw · q_pitch.
        [0.0, 0.0, z, -sy * sp, cy * sp, sy * cp, cy * cp]
    }

    #[test]
    fn the_gaze_error_is_the_angle_between_the_axis_and_the_pioneer() {
        let deg = |r: f64| r.to_degrees();
        // Straight ahead, 45° to the left at the camera's height.
        let c = camera(0.5, 0.0, 0.0);
        assert!((deg(gaze_error(&c, [1.0, 1.0, 0.5])) - 45.0).abs() < 1e-4);
        // Turned 45° left, the same point lies on the axis.
        let c = camera(0.5, std::f32::consts::FRAC_PI_4, 0.0);
        assert!(deg(gaze_error(&c, [1.0, 1.0, 0.5])).abs() < 1e-3);
        // Looking 30° down onto a point 30° below: on the axis; level: 30° off.
        let below = [1.0, 0.0, 0.5 - (30f64).to_radians().tan()];
        assert!(deg(gaze_error(&camera(0.5, 0.0, 30f32.to_radians()), below)).abs() < 1e-3);
        assert!((deg(gaze_error(&camera(0.5, 0.0, 0.0), below)) - 30.0).abs() < 1e-3);
        // Turned 90° left, a point on the right lies straight behind.
        let c = camera(0.5, std::f32::consts::FRAC_PI_2, 0.0);
        assert!((deg(gaze_error(&c, [0.0, -1.0, 0.5])) - 180.0).abs() < 1e-3);
        // The bearing and distance on the floor, from the camera.
        let (b, d) = bearing(&camera(0.5, 0.3, 0.2), &[1.0, -1.0, 0.0]);
        assert!((deg(b) + 45.0).abs() < 1e-4 && (d - 2f64.sqrt()).abs() < 1e-6);
    }

    fn scenario_file(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs/validate")
            .join(name)
    }

    #[test]
    fn a_scenario_jitters_the_pioneer_per_episode_within_its_bounds() {
        let (scenario, stage) = load_scenario(&scenario_file("1B.toml"), None).unwrap();
        let [x0, y0, h0] = scenario.pioneer.start;
        let [metres, degrees] = scenario.pioneer.jitter.unwrap();
        let cfg = validation_config(&stage);
        let start = |episode: u32| {
            let mut w = marta_sim::World::new(&cfg.sim(), 0);
            w.reset(crate::train::world_seed(&cfg, episode)).pioneer
        };
        let (a, b) = (start(1), start(2));
        assert_ne!((a.x, a.y, a.heading), (b.x, b.y, b.heading));
        for p in [a, b] {
            assert!((p.x - x0).abs() <= metres + 1e-5, "{p:?}");
            assert!((p.y - y0).abs() <= metres + 1e-5, "{p:?}");
            assert!(
                (p.heading - h0).abs() <= degrees.to_radians() + 1e-5,
                "{p:?}"
            );
        }
        assert_eq!(start(1), a, "the same episode seed gives the same start");
    }

    #[test]
    fn every_scenario_file_is_valid_and_jittered() {
        for exp in ["1A", "1B", "1C", "2A", "2B", "2C", "3A", "3B"] {
            let (s, _) = load_scenario(&scenario_file(&format!("{exp}.toml")), None).unwrap();
            assert_eq!(s.experiment, exp);
            assert_eq!((s.episodes, s.max_steps), (100, 500));
            assert_eq!(s.pioneer.jitter, Some([0.1, 15.0]), "{exp}");
        }
    }

    #[test]
    fn a_bad_criterion_is_named_by_its_key() {
        let (mut s, stage) = load_scenario(&scenario_file("2A.toml"), None).unwrap();
        let key = |s: &Scenario| s.check(stage.stage).map_err(|e| e.key);
        s.judge[0].at_most = Some(1.0);
        assert_eq!(key(&s), Err("judge[0].at_least".into()));
        s.judge[0].at_most = None;
        s.judge[0].against = vec![Baseline::Stage2];
        assert_eq!(key(&s), Err("judge[0].against".into()));
        s.judge[0].against.clear();
        s.judge[0].reason = " ".into();
        assert_eq!(key(&s), Err("judge[0].reason".into()));
        s.judge.clear();
        assert_eq!(key(&s), Err("judge".into()));
    }
}
