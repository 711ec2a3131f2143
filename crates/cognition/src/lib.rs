//! Marta's cognitive system, as docs/design.md describes it: working memory (the state from
//! the salience map), procedural memory (Q-rows, or a DQN network in their place), the
//! ε-greedy decision maker, the curiosity drive, volition, Q-learning and the reward
//! function.
//!
//! A pure library: it consumes the 16×16 salience map, the winner and the top-down
//! flags ([`Observation`]) and emits an action with its effects ([`Decision`]).

pub mod agent;
pub mod codelet;
pub mod config;
pub mod decision;
pub mod learner;
pub mod learning;
pub mod memory;
pub mod network;
pub mod procedural;
pub mod reward;
pub mod state;
pub mod task;
pub mod trace;

pub use agent::{Act, Agent};
pub use config::{
    AttentionalActions, CognitionConfig, CognitionConfigError, CuriosityMode, CuriosityScope,
    GoalSource, LimitRule, MotorReward, NetworkConfig, TopDownCredit, TopDownReward, TraceConfig,
};
pub use learner::{LEARNERS, Learner, LearnerEntry, LearnerKind};
pub use marta_vocab::{
    ActionGroup, ActionId, Choice, Emphasis, EpisodeEnd, Goals, Judge, Region, Stage, Term,
};
pub use memory::{MemoryError, ProceduralMemory};
pub use network::QNetwork;
pub use procedural::Memory;
pub use reward::RewardTerms;
pub use task::{Judgement, Task};
pub use trace::{Sighting, Trace};

pub use marta_vocab::MAX_ACTIONS;
pub use marta_vocab::grid::CELLS;

/// What cognition knows of the attention winner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WinnerInfo {
    /// Cell of the 16×16 grid.
    pub cell: usize,
    /// Whether it won through top-down attention.
    pub top_down: bool,
    /// Mean colour of its block, RGB 0–255.
    pub color: [f32; 3],
    /// Mean depth of its block, metres.
    pub depth: f32,
    /// Whether it lies on a moving stimulus.
    pub moving: bool,
}

/// One step's input.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// The salience map L, row-major.
    pub salience: &'a [f32; CELLS],
    /// The winner, or `None` for no salience.
    pub winner: Option<WinnerInfo>,
    /// The active top-down map's value at the winner (stage 3).
    pub top_down_at_winner: Option<f32>,
    /// The simulator says Marta fell.
    pub fell: bool,
    /// The joint limit the last action would have driven a joint beyond (the joint
    /// was held at it), if any.
    pub limit: Option<marta_vocab::JointLimit>,
    /// What the world saw of the Pioneer (screens, stage 4), for reacquisition.
    pub sighting: Sighting,
}

/// The chosen action and its effect on the actuators and on attention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Action id, 1–19.
    pub action: ActionId,
    /// Change of the neck yaw target, radians.
    pub yaw_delta: f32,
    /// Change of the head pitch target, radians.
    pub pitch_delta: f32,
    /// The fovea region after the action.
    pub fovea: Region,
    /// The emphasised top-down map after the action.
    pub emphasis: Option<Emphasis>,
    /// Volition's goals for top-down attention.
    pub goals: Goals,
}

/// Training learns and explores; test mode is greedy with frozen memory; the random
/// policy is validation's baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// ε-greedy with curiosity where the stage has it, with learning.
    Train,
    /// Greedy and frozen: ε = 0, curiosity off, no learning, no stored rows.
    Test,
    /// Uniformly random actions (ε = 1), curiosity off, no learning, no stored rows.
    Random,
}

impl Mode {
    /// Whether the memory learns (and stores new rows).
    pub fn learns(self) -> bool {
        self == Mode::Train
    }
}

/// Everything one step decided, for logging.
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport {
    /// Step index within the episode (0 first).
    pub step: u32,
    /// The state read off the salience map (and, in stage 4, the trace's bits).
    pub state: u32,
    /// The state had no row yet (one was created in training).
    pub new_row: bool,
    /// What the world saw of the Pioneer (stage 4's screens).
    pub sighting: Sighting,
    /// The Pioneer came out from behind a screen at this step (stage 4).
    pub reappeared: bool,
    /// The reward credited to the previous action, term by term.
    pub reward: RewardTerms,
    /// ε this episode.
    pub epsilon: f32,
    /// The curiosity drive's activation in this state.
    pub curiosity: f32,
    /// How the action was chosen (none when the episode ended).
    pub choice: Option<Choice>,
    /// The recalled Q-row (the first `actions` entries).
    pub q_values: [f32; MAX_ACTIONS],
    /// The command, or `None` once the episode has ended.
    pub command: Option<Decision>,
    /// Why the episode ended, at its last step.
    pub end: Option<EpisodeEnd>,
}

/// A seed for one episode from the run's seed: every random draw of an episode comes
/// from it, so a resumed run replays exactly (SplitMix64 finaliser).
pub fn episode_seed(run_seed: u64, stage: Stage, episode: u32) -> u64 {
    let mut z = run_seed
        ^ (u64::from(stage.number()) << 56)
        ^ u64::from(episode).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The cognitive system of one stage: the learner ([`Agent`]) in the task the world
/// sets ([`Task`]), stepped together as the cognition actor steps them.
pub struct Cognition {
    stage: Stage,
    task: Task,
    agent: Agent,
    ended: bool,
    report: StepReport,
}

impl Cognition {
    /// A cognitive system for `stage` (1–4) with `memory`, a table or a network
    /// (grown to the stage's actions if it comes from an earlier stage).
    pub fn new(
        cfg: &CognitionConfig,
        stage: Stage,
        memory: impl Into<Memory>,
        mode: Mode,
    ) -> Result<Self, CognitionConfigError> {
        let agent = Agent::new(cfg, stage, memory, mode)?;
        Ok(Self {
            stage,
            task: Task::new(cfg, stage),
            agent,
            ended: false,
            report: StepReport {
                step: 0,
                state: 0,
                new_row: false,
                sighting: Sighting::default(),
                reappeared: false,
                reward: RewardTerms::default(),
                epsilon: 0.0,
                curiosity: 0.0,
                choice: None,
                q_values: [0.0; MAX_ACTIONS],
                command: None,
                end: None,
            },
        })
    }

    /// The procedural memory.
    pub fn memory(&self) -> &Memory {
        self.agent.memory()
    }

    /// Hands the procedural memory back.
    pub fn into_memory(self) -> Memory {
        self.agent.into_memory()
    }

    /// The stage.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// The emphasis in force (set by actions 15–17).
    pub fn emphasis(&self) -> Option<Emphasis> {
        self.task.emphasis()
    }

    /// Volition's goals now.
    pub fn goals(&self) -> Goals {
        self.task.goals()
    }

    /// Actions in this stage.
    pub fn actions(&self) -> usize {
        self.agent.actions()
    }

    /// Starts `episode` (1-based) of `episodes` with its own seed: ε is set from the
    /// schedule, the fovea returns to the centre and the emphasis is cleared.
    pub fn begin_episode(&mut self, episode: u32, episodes: u32, seed: u64) {
        self.agent.begin_episode(episode, episodes, seed);
        self.task.begin_episode();
        self.ended = false;
    }

    /// Whether the episode has ended.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// One step: the task judges the last action and the episode's end, the learner
    /// credits it (and learns) and chooses, and the task applies the choice.
    pub fn step(&mut self, obs: &Observation<'_>) -> &StepReport {
        let judged = self.task.judge(obs);
        let emphasis = self.task.emphasis();
        let act = self.agent.step_in(
            obs.salience,
            self.task.trace_bits(),
            emphasis,
            judged.terms,
            judged.end,
        );
        let command = act.choice.map(|(a, _)| self.task.apply(a, obs.winner));
        self.ended = judged.end.is_some();
        self.report = StepReport {
            step: judged.step,
            state: act.state,
            new_row: act.new_row,
            sighting: judged.sighting,
            reappeared: judged.reappeared,
            reward: act.reward,
            epsilon: act.epsilon,
            curiosity: act.curiosity,
            choice: act.choice.map(|(_, c)| c),
            q_values: act.q_values,
            command,
            end: judged.end,
        };
        &self.report
    }
}
