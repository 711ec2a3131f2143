//! The measures of one episode, accumulated step by step from the ground truth.

use super::*;

/// A count and the part of it that qualified.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Share {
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

/// A sum and the count of its terms.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Sum {
    of: u32,
    total: f64,
}

impl Sum {
    fn add(&mut self, x: f64) {
        self.of += 1;
        self.total += x;
    }

    fn mean(self) -> f64 {
        if self.of == 0 {
            f64::NAN
        } else {
            self.total / f64::from(self.of)
        }
    }
}

/// What the world saw of the Pioneer at a judged step (stage 4's screens; both false
/// elsewhere).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct Seen {
    /// It came out from behind a screen at this step.
    pub reappeared: bool,
    /// A screen hides it.
    pub hidden: bool,
}

/// Accumulates one episode's measures, step by step.
#[derive(Debug, Clone)]
pub(super) struct Tracker {
    half_fov: f64,
    steps: u32,
    reward: f64,
    synchrony: Share,
    top_down: Share,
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
    /// Whether the Pioneer has left the start view.
    left: bool,
    /// The yaw toward the Pioneer's side, summed over the steps it is outside the
    /// start view.
    toward: Sum,
    /// Actions taken, by id − 1, and the last one.
    actions: [u32; marta_vocab::MAX_ACTIONS],
    last_action: Option<u8>,
    /// How the episode ended.
    end: Option<marta_vocab::EpisodeEnd>,
    /// Stage 4: reappearances from behind a screen, those reacquired, whether this
    /// step's Pioneer is hidden, and the hidden steps with the winner on a screen.
    reappeared: u32,
    reacquired: u32,
    hidden: bool,
    searched: u32,
}

impl Tracker {
    /// `half_fov`: half the camera's field of view, radians.
    pub(super) fn new(half_fov: f64) -> Self {
        Self {
            half_fov,
            steps: 0,
            reward: 0.0,
            synchrony: Share::default(),
            top_down: Share::default(),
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
            left: false,
            toward: Sum::default(),
            actions: [0; marta_vocab::MAX_ACTIONS],
            last_action: None,
            end: None,
            reappeared: 0,
            reacquired: 0,
            hidden: false,
            searched: 0,
        }
    }

    /// The action taken at this step (a cause of how the episode ends).
    pub(super) fn took(&mut self, action: ActionId) {
        self.actions[action.index()] += 1;
        self.last_action = Some(action.get());
    }

    /// How the episode ended.
    pub(super) fn ended(&mut self, end: Option<marta_vocab::EpisodeEnd>) {
        self.end = end;
    }

    /// A judgement of the last action (every step; none before the first action at
    /// step 0): its reward counts the world's terms only.
    pub(super) fn judged(&mut self, step: u32, r: &marta_vocab::RewardTerms, seen: Seen) {
        self.reward += f64::from(r.world());
        self.reappeared += u32::from(seen.reappeared);
        self.reacquired += u32::from(r[marta_vocab::Term::Reacquire] >= 1.0);
        self.hidden = seen.hidden;
        if step > 0 {
            self.synchrony.add(r[marta_vocab::Term::Actuator] >= 1.0);
            self.top_down.add(r[marta_vocab::Term::TopDown] >= 1.0);
        }
    }

    /// A step at which an action is taken, seen in `frame` with `sal`; `unseen`:
    /// whether the memory had no row for the state (`None` for a policy without one).
    pub(super) fn act(
        &mut self,
        frame: &marta_runtime::Frame,
        sal: &marta_runtime::Salience,
        unseen: Option<bool>,
    ) -> Result<(), marta_runtime::MessageError> {
        let cell = winner_cell(frame, sal)?;
        self.observe(&View::of(frame), cell, unseen);
        Ok(())
    }

    /// A step at which an action is taken: its ground truth `view` and what the
    /// winner's cell holds (`None`: no winner).
    pub(super) fn observe(&mut self, view: &View, cell: Option<Cell>, unseen: Option<bool>) {
        let on = cell == Some(Cell::Pioneer);
        let error = gaze_error(&view.camera, pioneer_centre(&view.pioneer));
        let cone = error <= self.half_fov;
        let (bearing, distance) = bearing(&view.camera, &view.pioneer);
        let in_view = bearing.abs() <= self.half_fov;
        if !in_view {
            self.left = true;
            self.toward.add(f64::from(view.yaw) * bearing.signum());
        }
        if let Some(u) = unseen {
            self.unseen.add(u);
        }
        self.on_target.add(on);
        self.searched += u32::from(self.hidden && cell == Some(Cell::Screen));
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
        if self.left {
            self.on_after.add(on);
            self.follow.add(cone);
        }
        if distance >= f64::from(FAR_METRES) {
            self.on_far.add(on);
        }
        self.steps += 1;
    }

    pub(super) fn finish(&self) -> Episode {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let steps = f64::from(self.steps);
        Episode {
            steps,
            reward: self.reward,
            synchrony: self.synchrony.get(),
            top_down: self.top_down.get(),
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
            turn_toward: self.toward.mean(),
            reacquired: if self.reappeared == 0 {
                f64::NAN
            } else {
                f64::from(self.reacquired) / f64::from(self.reappeared)
            },
            search: f64::from(self.searched),
            end: self.end,
            last_action: self.last_action,
            actions: self.actions,
        }
    }
}

/// The measures of one episode (NaN where the episode gives a measure no value, as an
/// "after it left" share in an episode where it never left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// Actions taken.
    pub steps: f64,
    /// The world's reward (its terms, `RewardTerms::world`).
    pub reward: f64,
    /// Share of judged steps whose actuator term is +1.
    pub synchrony: f64,
    /// Share of judged steps whose top-down term is +1.
    pub top_down: f64,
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
    /// The head's yaw toward the Pioneer's side while it is outside the start view,
    /// radians (mean over those steps).
    pub turn_toward: f64,
    /// Stage 4: the share of its reappearances from behind a screen that the gaze
    /// cone held within the reacquisition window (none without a reappearance).
    pub reacquired: f64,
    /// Stage 4: the steps the winner spent on a screen while it hid the Pioneer.
    pub search: f64,
    /// How it ended (not a measure: a cause of the others).
    pub end: Option<marta_vocab::EpisodeEnd>,
    /// The last action taken.
    pub last_action: Option<u8>,
    /// Actions taken, by id − 1.
    pub actions: [u32; marta_vocab::MAX_ACTIONS],
}

impl Episode {
    /// An episode with no value for any measure (for building test cases).
    pub fn none() -> Self {
        let n = f64::NAN;
        Self {
            steps: n,
            reward: n,
            synchrony: n,
            top_down: n,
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
            reacquired: n,
            search: n,
            end: None,
            last_action: None,
            actions: [0; marta_vocab::MAX_ACTIONS],
        }
    }
}

/// A measure of one episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Actions taken.
    Steps,
    /// The world's reward: the sum of its terms.
    Reward,
    /// Share of judged steps whose actuator term is +1.
    Synchrony,
    /// Share of judged steps whose top-down term is +1 (stage 3).
    TopDown,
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
    /// The head's yaw from the start pose toward the side the Pioneer is on (yaw times
    /// the sign of its bearing), averaged over the steps it is outside the start
    /// view, radians.
    TurnToward,
    /// Stage 4: the share of reappearances from behind a screen reacquired within the
    /// window.
    Reacquired,
    /// Stage 4: steps with the winner on a screen while it hid the Pioneer.
    Search,
}

impl Measure {
    /// The name in scenario files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Steps => "steps",
            Self::Reward => "reward",
            Self::Synchrony => "synchrony",
            Self::TopDown => "top_down",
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
            Self::Reacquired => "reacquired",
            Self::Search => "search",
        }
    }

    /// Its value in episode `e` (NaN where the episode gives it none).
    pub fn of(self, e: &Episode) -> f64 {
        match self {
            Self::Steps => e.steps,
            Self::Reward => e.reward,
            Self::Synchrony => e.synchrony,
            Self::TopDown => e.top_down,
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
            Self::Reacquired => e.reacquired,
            Self::Search => e.search,
        }
    }
}
