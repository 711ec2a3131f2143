//! The task the world sets, seen from outside the learner: what an action does to the
//! head, the fovea and volition's goals; the reward terms that the world judges
//! (`Judge::World`: the actuator rule, top-down, the penalty, the fixed bonus); and
//! when the episode ends. The terms that only the learner can judge (a new row,
//! curiosity) are [`Agent`](crate::Agent)'s.

use crate::config::{
    AttentionalActions, CognitionConfig, GoalSource, LimitRule, TopDownCredit, TopDownReward,
};
use crate::reward::{self, RewardTerms};
use crate::trace::{Reacquisition, TraceMemory};
use crate::{Decision, Goals, Observation, WinnerInfo};
use marta_vocab::{ActionGroup, ActionId, Emphasis, EpisodeEnd, JointLimit, Region, Stage, Term};

/// What the last action was, for judging its outcome.
#[derive(Debug, Clone, Copy)]
struct LastAction {
    action: ActionId,
    winner: Option<usize>,
    yaw: f32,
    pitch: f32,
}

/// The world's side of one step: the terms it judged and whether the episode ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Judgement {
    /// Step index within the episode (0 first).
    pub step: u32,
    /// The world's terms of the last action (zeros at step 0).
    pub terms: RewardTerms,
    /// Why the episode ends at this step.
    pub end: Option<EpisodeEnd>,
    /// What the world saw of the Pioneer (stage 4's screens).
    pub sighting: crate::Sighting,
    /// The Pioneer came out from behind a screen at this step (stage 4).
    pub reappeared: bool,
}

impl Judgement {
    /// The world's reward for the last action (the learner's terms are its own).
    pub fn reward(&self) -> f32 {
        self.terms.world()
    }

    /// Whether the episode ran out of steps (a Gym truncation).
    pub fn truncated(&self) -> bool {
        self.end == Some(EpisodeEnd::MaxSteps)
    }

    /// Whether the episode ended for any other reason: a fall, a joint limit, no
    /// salience (a Gym termination).
    pub fn terminated(&self) -> bool {
        self.end.is_some() && !self.truncated()
    }
}

/// The task's state over an episode: the step count, the run without salience, the
/// fovea, the emphasis, volition's goals, the last action and (stage 4) the trace
/// and the reacquisition window.
#[derive(Debug, Clone)]
pub struct Task {
    cfg: CognitionConfig,
    stage: Stage,
    trace: TraceMemory,
    reacquisition: Reacquisition,
    t: u32,
    no_salience_run: u32,
    fovea: Region,
    emphasis: Option<Emphasis>,
    goals: Goals,
    last: Option<LastAction>,
}

impl Task {
    /// The task of `cfg` (already validated) in `stage`, before its first episode.
    pub fn new(cfg: &CognitionConfig, stage: Stage) -> Self {
        let mut task = Self {
            cfg: cfg.clone(),
            stage,
            trace: TraceMemory::default(),
            reacquisition: Reacquisition::default(),
            t: 0,
            no_salience_run: 0,
            fovea: Region::Centre,
            emphasis: None,
            goals: initial_goals(cfg),
            last: None,
        };
        task.begin_episode();
        task
    }

    /// Starts an episode: the fovea returns to the centre, the emphasis is cleared and
    /// the goals are the configured ones.
    pub fn begin_episode(&mut self) {
        self.t = 0;
        self.no_salience_run = 0;
        self.fovea = Region::Centre;
        self.emphasis = None;
        self.goals = initial_goals(&self.cfg);
        self.last = None;
        self.trace.clear();
        self.reacquisition.clear();
    }

    /// The trace's bits for the state: none before stage 4 or with `trace.state` off.
    pub fn trace_bits(&self) -> u32 {
        if self.stage.has_trace() && self.cfg.trace.state {
            self.trace.bits()
        } else {
            0
        }
    }

    /// The emphasis in force (set by actions 15–17).
    pub fn emphasis(&self) -> Option<Emphasis> {
        self.emphasis
    }

    /// Volition's goals now.
    pub fn goals(&self) -> Goals {
        self.goals
    }

    /// The fovea's region now.
    pub fn fovea(&self) -> Region {
        self.fovea
    }

    /// Steps judged this episode.
    pub fn steps(&self) -> u32 {
        self.t
    }

    /// Judges the outcome of the last action in `obs` and whether the episode ends.
    pub fn judge(&mut self, obs: &Observation<'_>) -> Judgement {
        if obs.winner.is_none() {
            self.no_salience_run += 1;
        } else {
            self.no_salience_run = 0;
        }
        let end = self.end(obs);
        let seen = self.reacquisition.judge(obs.sighting, &self.cfg.trace);
        if self.stage.has_trace() {
            let tol = self.cfg.feature_tolerance();
            self.trace.update(
                obs.winner.as_ref(),
                self.cfg.goal_color,
                &tol,
                self.cfg.trace.span,
            );
        }
        let mut terms = self.terms(obs, end);
        if seen.reacquired && self.stage.has_trace() && self.last.is_some() {
            terms[Term::Reacquire] = 1.0;
        }
        let judgement = Judgement {
            step: self.t,
            terms,
            end,
            sighting: obs.sighting,
            reappeared: seen.reappeared,
        };
        self.t += 1;
        judgement
    }

    /// Whether, and why, the episode ends at this step.
    fn end(&self, obs: &Observation<'_>) -> Option<EpisodeEnd> {
        if obs.fell {
            Some(EpisodeEnd::Fell)
        } else if obs.limit.is_some() && self.last.is_some() && self.cfg.limits == LimitRule::End {
            Some(EpisodeEnd::JointLimit)
        } else if self.no_salience_run > self.cfg.no_salience_limit {
            Some(EpisodeEnd::NoSalience)
        } else if self.t >= self.cfg.max_steps {
            Some(EpisodeEnd::MaxSteps)
        } else {
            None
        }
    }

    /// The world's terms of the last action's reward (none before the first action).
    fn terms(&self, obs: &Observation<'_>, end: Option<EpisodeEnd>) -> RewardTerms {
        let mut terms = RewardTerms::default();
        let Some(last) = self.last else {
            return terms;
        };
        let winner = obs.winner.map(|w| w.cell);
        if reward::actuator_on_winner(
            self.cfg.motor_reward,
            last.action,
            last.winner,
            winner,
            made(last.yaw, last.pitch, obs.limit),
            self.fovea,
        ) {
            terms[Term::Actuator] = 1.0;
        }
        if self.top_down_paid(obs, last.action) {
            terms[Term::TopDown] = 1.0;
        }
        terms[Term::Bonus] = self.cfg.step_reward;
        if last.action.group() == ActionGroup::Attentional {
            terms[Term::Bonus] += self.cfg.attentional_reward;
        }
        terms[Term::Penalty] = match end {
            Some(EpisodeEnd::MaxSteps) => self.cfg.max_steps_penalty,
            Some(_) => self.cfg.penalty,
            None => 0.0,
        };
        terms
    }

    /// Whether the top-down term pays for the last action, by `top_down_reward`.
    fn top_down_paid(&self, obs: &Observation<'_>, action: ActionId) -> bool {
        let credited = match self.cfg.top_down_credit {
            TopDownCredit::EveryStep => true,
            TopDownCredit::OnAction => action.group() == ActionGroup::TopDown,
        };
        let Some(emphasis) = self.emphasis.filter(|_| self.cfg.volition && credited) else {
            return false;
        };
        match self.cfg.top_down_reward {
            TopDownReward::Off => false,
            TopDownReward::Band => obs
                .top_down_at_winner
                .is_some_and(|v| v >= self.cfg.top_down_threshold),
            TopDownReward::Feature => obs.winner.is_some_and(|w| {
                reward::holds_goal(emphasis, &w, &self.goals, &self.cfg.feature_tolerance())
            }),
        }
    }

    /// Applies `action` (seen with `winner`): its effect on the head, the fovea and the
    /// emphasis, and volition's new goals.
    pub fn apply(&mut self, action: ActionId, winner: Option<WinnerInfo>) -> Decision {
        let (yaw, pitch) = self.effect(action, winner);
        if self.cfg.volition
            && self.cfg.goals == GoalSource::Winner
            && let Some(w) = winner
        {
            self.goals.region = Region::of(w.cell / 16, w.cell % 16);
            if w.depth.is_finite() && w.depth > 0.0 {
                self.goals.distance = w.depth;
            }
            if w.moving {
                self.goals.color = w.color;
            }
        }
        self.last = Some(LastAction {
            action,
            winner: winner.map(|w| w.cell),
            yaw,
            pitch,
        });
        Decision {
            action,
            yaw_delta: yaw,
            pitch_delta: pitch,
            fovea: self.fovea,
            emphasis: self.emphasis,
            goals: self.goals,
        }
    }

    /// The neck and head steps of `action`; it moves the fovea or sets the emphasis.
    fn effect(&mut self, action: ActionId, winner: Option<WinnerInfo>) -> (f32, f32) {
        let step = self.cfg.neck_step;
        match action.get() {
            2 => (-step, 0.0),
            3 => (step, 0.0),
            4 => (0.0, -step),
            5 => (0.0, step),
            6..=10 => {
                self.fovea = Region::ALL[action.index() - 5];
                (0.0, 0.0)
            }
            11..=14 => self.attentional(action.get(), winner),
            15 => self.emphasise(Emphasis::Color),
            16 => self.emphasise(Emphasis::Distance),
            17 => self.emphasise(Emphasis::Region),
            18 => self.toward_trace(),
            19 => self.fovea_on_trace(),
            _ => (0.0, 0.0),
        }
    }

    /// Action 18: one yaw step toward the trace's side (left is +yaw); none without.
    fn toward_trace(&self) -> (f32, f32) {
        let step = self.cfg.neck_step;
        match self.trace.trace() {
            Some(t) if t.cell % 16 < 8 => (step, 0.0),
            Some(_) => (-step, 0.0),
            None => (0.0, 0.0),
        }
    }

    /// Action 19: the fovea onto the trace's region (the head holds); none without.
    fn fovea_on_trace(&mut self) -> (f32, f32) {
        if let Some(t) = self.trace.trace() {
            self.fovea = Region::of(t.cell / 16, t.cell % 16);
        }
        (0.0, 0.0)
    }

    /// The head step of attentional action `id` (11–14) under the configured reading.
    fn attentional(&self, id: u8, winner: Option<WinnerInfo>) -> (f32, f32) {
        let step = self.cfg.neck_step;
        // The yaw and pitch that turn the view toward the fovea's region (none from the
        // centre): left is +yaw, up is −pitch. `0.0 - x` keeps a zero positive.
        let (fovea_yaw, fovea_pitch) = match self.fovea {
            Region::TopLeft => (step, -step),
            Region::TopRight => (-step, -step),
            Region::BottomLeft => (step, step),
            Region::BottomRight => (-step, step),
            Region::Centre => (0.0, 0.0),
        };
        match (self.cfg.attentional_actions, id) {
            (AttentionalActions::Fovea, 11) => (fovea_yaw, 0.0),
            (AttentionalActions::Fovea, 12) => (0.0 - fovea_yaw, 0.0),
            (AttentionalActions::Fovea, 13) => (0.0, fovea_pitch),
            (AttentionalActions::Fovea, _) => (0.0, 0.0 - fovea_pitch),
            (AttentionalActions::WinnerFovea, 11) => {
                let left = |w: WinnerInfo| w.cell % 16 < 8;
                (
                    winner.map_or(0.0, |w| if left(w) { step } else { -step }),
                    0.0,
                )
            }
            (AttentionalActions::WinnerFovea, 12) => {
                let up = |w: WinnerInfo| w.cell / 16 < 8;
                (
                    0.0,
                    winner.map_or(0.0, |w| if up(w) { -step } else { step }),
                )
            }
            (AttentionalActions::WinnerFovea, 13) => (fovea_yaw, 0.0),
            (AttentionalActions::WinnerFovea, _) => (0.0, fovea_pitch),
        }
    }

    fn emphasise(&mut self, e: Emphasis) -> (f32, f32) {
        self.emphasis = Some(e);
        (0.0, 0.0)
    }
}

/// The head step actually made: an axis held at the joint limit it was driven
/// beyond did not move (under `limits = "clamp"`; under `end` the episode ends).
fn made(yaw: f32, pitch: f32, limit: Option<JointLimit>) -> (f32, f32) {
    match limit {
        Some(JointLimit::YawLow | JointLimit::YawHigh) => (0.0, pitch),
        Some(JointLimit::PitchLow | JointLimit::PitchHigh) => (yaw, 0.0),
        None => (yaw, pitch),
    }
}

/// The configured goals.
fn initial_goals(cfg: &CognitionConfig) -> Goals {
    Goals {
        color: cfg.goal_color,
        distance: cfg.goal_distance,
        region: Region::Centre,
    }
}
