//! The cognition parameters (the `[cognition]` section), with the defaults of docs/cognition.md.

use crate::learner::LearnerKind;
use serde::{Deserialize, Serialize};

/// A parameter that is out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid value for `{key}`: {reason}")]
pub struct CognitionConfigError {
    /// Dotted key, e.g. `cognition.alpha`.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

/// The default `goal_color_tolerance`: half the chromaticity distance (L∞) from the
/// Pioneer's red to the nearest other colour of the scene (Marta's cloth, 0.385);
/// docs/cognition.md derives it.
pub const GOAL_COLOR_TOLERANCE: f32 = 0.19;
/// The default `goal_distance_tolerance`, metres: the Pioneer's half length (0.2275 m, rounded up), so that
/// a cell on its body counts at the goal distance when its centre is there.
pub const GOAL_DISTANCE_TOLERANCE: f32 = 0.23;
/// The default `object_saturation`: midway between the most saturated background
/// colour (the sky, 0.067) and the least saturated block or Pioneer colour (the
/// green block, 0.367).
pub const OBJECT_SATURATION: f32 = 0.22;

/// Every parameter of the cognitive system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CognitionConfig {
    /// Learning rate α.
    pub alpha: f32,
    /// Discount γ.
    pub gamma: f32,
    /// ε in the first episode.
    pub epsilon_start: f32,
    /// ε in the last episode.
    pub epsilon_end: f32,
    /// A new Q-row starts uniform in [0, init_max).
    pub init_max: f32,
    /// Neck step of the motor actions, radians (0.10 in stage 1, 0.05 later).
    pub neck_step: f32,
    /// The curiosity drive (stages 2–3).
    pub curiosity: bool,
    /// Top-down attention and volition (stage 3).
    pub volition: bool,
    /// An episode ends when more than this many steps in a row had no salience.
    pub no_salience_limit: u32,
    /// Steps after which an episode ends.
    pub max_steps: u32,
    /// The failure reward.
    pub penalty: f32,
    /// The reward of the step that reaches `max_steps` (0 in the paper; the
    /// authors' code: −100).
    pub max_steps_penalty: f32,
    /// A reward paid on every step (0 in the paper; the authors' code: +1).
    pub step_reward: f32,
    /// A reward for each attentional action 11–14 in stage 3, whatever it does (0
    /// in the paper; the authors' code: +1).
    pub attentional_reward: f32,
    /// A top-down hit needs the active map to be at least this at the winner.
    pub top_down_threshold: f32,
    /// The default colour goal (the Pioneer's red), RGB 0–255.
    pub goal_color: [f32; 3],
    /// The default distance goal, metres.
    pub goal_distance: f32,
    /// How the curiosity drive acts: on the choice, on the reward, or not at all.
    pub curiosity_mode: CuriosityMode,
    /// Where an action counts as tried: anywhere this episode, in this state this
    /// episode, or in this state since its row was made.
    pub curiosity_scope: CuriosityScope,
    /// What the motor reward looks at: the winner at the edge after the move, in the
    /// half after it, or before it.
    pub motor_reward: MotorReward,
    /// What pays the top-down term: the winner's cell holding the emphasised goal
    /// (`feature`), the active map ≥ the threshold (`band`), or nothing (`off`).
    pub top_down_reward: TopDownReward,
    /// Under `feature`: the largest chromaticity distance (L∞) from the goal colour.
    pub goal_color_tolerance: f32,
    /// Under `feature`: the largest distance from the goal distance, metres.
    pub goal_distance_tolerance: f32,
    /// Under `feature`: the least chromatic saturation (L∞ distance from grey) of an
    /// object, so that floor, walls and sky are never at the goal distance.
    pub object_saturation: f32,
    /// Which head moves actions 11–14 make (stage 3).
    pub attentional_actions: AttentionalActions,
    /// When a top-down hit is credited: after every action, or only a top-down one.
    pub top_down_credit: TopDownCredit,
    /// Where volition's goals come from.
    pub goals: GoalSource,
    /// What an action that would pass a joint limit does to the episode.
    pub limits: LimitRule,
    /// Which learner of the registry holds procedural memory: the paper's Q-table
    /// (the default) or a DQN network.
    pub learner: LearnerKind,
    /// The network learner's settings (`[cognition.network]`).
    pub network: NetworkConfig,
    /// Stage 4's trace and reacquisition (`[cognition.trace]`, ours).
    pub trace: TraceConfig,
}

/// Stage 4's trace of a lost Pioneer and its reacquisition (ours, not the paper's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TraceConfig {
    /// Whether the trace's bits enter the state (false: the no-trace variant; actions
    /// 18–19 still act on the trace).
    pub state: bool,
    /// Steps a trace lasts after the loss (ours: 40, 8 s, longer than stage 4's screen
    /// hides the Pioneer at 0.3 m/s).
    pub span: u32,
    /// Steps after a reappearance in which the gaze cone must hold the Pioneer for
    /// the reacquisition term (ours: 5, 1 s).
    pub window: u32,
}

impl Default for TraceConfig {
    fn default() -> Self {
        Self {
            state: true,
            span: 40,
            window: 5,
        }
    }
}

/// The DQN network learner's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Transitions the experience replay holds (the authors' later code: 10,000).
    pub replay: u32,
    /// Transitions per minibatch update (the authors' later code: 32).
    pub batch: u32,
    /// Learning steps between hard updates of the target network (the authors'
    /// later code: 500).
    pub target_period: u32,
    /// Adam's learning rate (ours: 1e-3, Adam's usual default).
    pub learning_rate: f32,
    /// Sizes of the hidden layers, first to last (ours: one layer of 64).
    pub hidden: Vec<u32>,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            replay: 10_000,
            batch: 32,
            target_period: 500,
            learning_rate: 1e-3,
            hidden: vec![64],
        }
    }
}

/// How the curiosity drive acts (the paper's text admits the first two).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CuriosityMode {
    /// An action that was untried when chosen earns +c (the authors' code).
    #[default]
    Reward,
    /// When the decision maker exploits, with probability c it picks an untried action.
    Choice,
    /// No curiosity.
    Off,
}

/// Where an action counts as already tried.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CuriosityScope {
    /// Anywhere in the current episode (the authors' code).
    #[default]
    Episode,
    /// In the current state during this episode (the text's "in a particular state").
    State,
    /// In the current state since its row was made, kept with the memory across
    /// episodes and stages (the text's "each new scheme not found in the memory").
    Memory,
}

/// What the motor reward of a head move looks at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotorReward {
    /// After the move, the winner lies in the outermost column or row on the side
    /// the head moved toward; a still head is paid for a winner in the centre (the
    /// paper's figure, the authors' code).
    #[default]
    Edge,
    /// As `edge`, with the half of the image toward the move in place of the
    /// outermost column or row (an earlier reading).
    Emerge,
    /// The winner is in the centre after the action, or the head moved toward the
    /// half where the winner was before it (an earlier reading).
    Toward,
}

/// What pays the top-down reward term (stage 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TopDownReward {
    /// The winner's cell holds the emphasised goal: its colour, or an object at its
    /// distance, or (region) either of these inside the goal region.
    #[default]
    Feature,
    /// The active top-down map is at least `top_down_threshold` at the winner (an
    /// earlier reading; it pays on the floor too).
    Band,
    /// No top-down term (the authors' tabular code).
    Off,
}

/// Which head moves the attentional actions 11–14 make.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AttentionalActions {
    /// 11 yaw toward the fovea's region, 12 yaw away, 13 pitch toward, 14 pitch away;
    /// no move while the fovea is the centre (the authors' code).
    #[default]
    Fovea,
    /// 11/12 yaw/pitch toward the winner, 13/14 yaw/pitch toward the fovea's region
    /// (an earlier reading).
    WinnerFovea,
}

/// When the top-down reward is credited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TopDownCredit {
    /// After every action while a map is emphasised.
    #[default]
    EveryStep,
    /// Only after a top-down action (15–17).
    OnAction,
}

/// Where volition's goals come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GoalSource {
    /// Fixed by the config: `goal_color`, `goal_distance` and the centre region.
    #[default]
    Config,
    /// Copied from the current winner after every action (the earlier reading).
    Winner,
}

/// What an action that would drive a joint beyond its limit does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitRule {
    /// The episode ends with the penalty (the paper's text).
    #[default]
    End,
    /// The joint saturates at the limit and the episode goes on (the authors' code).
    Clamp,
}

impl AttentionalActions {
    /// The short name of `action` under this reading (11–14 differ by reading).
    pub fn action_name(self, action: marta_vocab::ActionId) -> &'static str {
        match (self, action.get()) {
            (Self::WinnerFovea, 11) => "yaw-to-winner",
            (Self::WinnerFovea, 12) => "pitch-to-winner",
            (Self::WinnerFovea, 13) => "yaw-to-fovea",
            (Self::WinnerFovea, 14) => "pitch-to-fovea",
            // The vocabulary names 11–14 as the default reading moves the head.
            _ => action.name(),
        }
    }
}

impl Default for CognitionConfig {
    fn default() -> Self {
        Self {
            alpha: 0.9,
            gamma: 0.99,
            epsilon_start: 0.95,
            epsilon_end: 0.0,
            init_max: 0.01,
            neck_step: 0.1,
            curiosity: false,
            volition: false,
            no_salience_limit: 5,
            max_steps: 500,
            penalty: -10.0,
            max_steps_penalty: 0.0,
            step_reward: 0.0,
            attentional_reward: 0.0,
            top_down_threshold: 0.5,
            goal_color: [139.0, 15.0, 12.0],
            goal_distance: 1.5,
            curiosity_mode: CuriosityMode::Reward,
            curiosity_scope: CuriosityScope::Episode,
            motor_reward: MotorReward::Edge,
            top_down_reward: TopDownReward::Feature,
            goal_color_tolerance: GOAL_COLOR_TOLERANCE,
            goal_distance_tolerance: GOAL_DISTANCE_TOLERANCE,
            object_saturation: OBJECT_SATURATION,
            attentional_actions: AttentionalActions::Fovea,
            top_down_credit: TopDownCredit::EveryStep,
            goals: GoalSource::Config,
            limits: LimitRule::End,
            learner: LearnerKind::default(),
            network: NetworkConfig::default(),
            trace: TraceConfig::default(),
        }
    }
}

fn range(key: &str, v: f32, lo: f32, hi: f32) -> Result<(), CognitionConfigError> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(CognitionConfigError {
            key: format!("cognition.{key}"),
            reason: format!("{v} is outside [{lo}, {hi}]"),
        });
    }
    Ok(())
}

impl CognitionConfig {
    /// The tolerances of the `feature` top-down rule.
    pub fn feature_tolerance(&self) -> crate::reward::FeatureTolerance {
        crate::reward::FeatureTolerance {
            color: self.goal_color_tolerance,
            distance: self.goal_distance_tolerance,
            saturation: self.object_saturation,
        }
    }

    /// Range-checks every parameter.
    pub fn validate(&self) -> Result<(), CognitionConfigError> {
        range("alpha", self.alpha, 0.0, 1.0)?;
        range("gamma", self.gamma, 0.0, 1.0)?;
        range("epsilon_start", self.epsilon_start, 0.0, 1.0)?;
        range("epsilon_end", self.epsilon_end, 0.0, 1.0)?;
        range("init_max", self.init_max, 0.0, 1.0)?;
        range("neck_step", self.neck_step, 0.001, 1.0)?;
        range("penalty", self.penalty, -1000.0, 0.0)?;
        range("max_steps_penalty", self.max_steps_penalty, -1000.0, 0.0)?;
        range("step_reward", self.step_reward, -100.0, 100.0)?;
        range("attentional_reward", self.attentional_reward, -100.0, 100.0)?;
        range("goal_color_tolerance", self.goal_color_tolerance, 0.0, 1.0)?;
        range(
            "goal_distance_tolerance",
            self.goal_distance_tolerance,
            0.0,
            100.0,
        )?;
        range("object_saturation", self.object_saturation, 0.0, 1.0)?;
        range("top_down_threshold", self.top_down_threshold, 0.0, 1.0)?;
        range("goal_distance", self.goal_distance, 0.01, 100.0)?;
        for (i, c) in self.goal_color.iter().enumerate() {
            range(&format!("goal_color[{i}]"), *c, 0.0, 255.0)?;
        }
        for (key, v) in [
            ("no_salience_limit", self.no_salience_limit),
            ("max_steps", self.max_steps),
            ("trace.span", self.trace.span),
            ("trace.window", self.trace.window),
        ] {
            if v == 0 || v > 1_000_000 {
                return Err(CognitionConfigError {
                    key: format!("cognition.{key}"),
                    reason: format!("{v} must lie in 1..=1000000"),
                });
            }
        }
        self.network.validate()
    }
}

/// An error unless `lo <= v <= hi`, under `cognition.network.{key}`.
fn count(key: &str, v: u32, lo: u32, hi: u32) -> Result<(), CognitionConfigError> {
    if v < lo || v > hi {
        return Err(CognitionConfigError {
            key: format!("cognition.network.{key}"),
            reason: format!("{v} must lie in {lo}..={hi}"),
        });
    }
    Ok(())
}

impl NetworkConfig {
    /// Range-checks every setting (the batch cannot exceed the replay it samples).
    pub fn validate(&self) -> Result<(), CognitionConfigError> {
        count("replay", self.replay, 1, 1_000_000)?;
        count("batch", self.batch, 1, self.replay.min(4096))?;
        count("target_period", self.target_period, 1, 1_000_000)?;
        range("network.learning_rate", self.learning_rate, 1e-7, 1.0)?;
        if !(1..=4).contains(&self.hidden.len()) {
            return Err(CognitionConfigError {
                key: "cognition.network.hidden".into(),
                reason: format!("{} layers; give 1 to 4", self.hidden.len()),
            });
        }
        for (i, h) in self.hidden.iter().enumerate() {
            count(&format!("hidden[{i}]"), *h, 1, 4096)?;
        }
        Ok(())
    }
}
