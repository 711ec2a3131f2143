//! Marta's cognitive system, as docs/design.md describes it: working memory (the state from
//! the salience map), procedural memory (Q-rows), the ε-greedy decision maker, the
//! curiosity drive, volition, Q-learning and the reward function.
//!
//! A pure library: it consumes the 16×16 salience map, the winner and the top-down
//! flags ([`Observation`]) and emits an action with its effects ([`Decision`]).

pub mod codelet;
pub mod config;
pub mod decision;
pub mod learning;
pub mod memory;
pub mod reward;
pub mod state;

pub use config::{
    CognitionConfig, ConfigError, CuriosityMode, CuriosityScope, GoalSource, LimitRule,
};
pub use marta_vocab::{ActionGroup, ActionId, Choice, Emphasis, EpisodeEnd, Region, Stage};
pub use memory::{MemoryError, ProceduralMemory};
pub use reward::RewardTerms;

use rand::SeedableRng;
use rand::rngs::StdRng;

/// Cells of the salience map (16×16).
pub const SALIENCE_CELLS: usize = 256;
/// The most actions any stage has.
pub const MAX_ACTIONS: usize = 17;

/// The goals volition hands to top-down attention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goals {
    /// Goal colour, RGB 0–255.
    pub color: [f32; 3],
    /// Goal distance, metres.
    pub distance: f32,
    /// Goal region.
    pub region: Region,
}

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
    pub salience: &'a [f32; SALIENCE_CELLS],
    /// The winner, or `None` for no salience.
    pub winner: Option<WinnerInfo>,
    /// The active top-down map's value at the winner (stage 3).
    pub top_down_at_winner: Option<f32>,
    /// The simulator says Marta fell.
    pub fell: bool,
    /// The last action would have driven a joint beyond its limit.
    pub limit_exceeded: bool,
}

/// The chosen action and its effect on the actuators and on attention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Action id, 1–17.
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
    /// The state read off the salience map.
    pub state: u16,
    /// The state had no row yet (one was created in training).
    pub new_row: bool,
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

#[derive(Debug, Clone, Copy)]
struct Previous {
    state: u16,
    action_index: usize,
    winner: Option<usize>,
    yaw: f32,
    pitch: f32,
    /// The curiosity reward the action earned (`curiosity_mode = reward`).
    bonus: f32,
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

/// The cognitive system of one stage.
pub struct Cognition {
    cfg: CognitionConfig,
    stage: Stage,
    mode: Mode,
    actions: usize,
    memory: ProceduralMemory,
    rng: StdRng,
    epsilon: f32,
    t: u32,
    previous: Option<Previous>,
    no_salience_run: u32,
    fovea: Region,
    emphasis: Option<Emphasis>,
    goals: Goals,
    /// Per state: (episode generation, bitmask of actions tried).
    tried: Vec<(u32, u32)>,
    /// The actions tried anywhere this episode (`curiosity_scope = episode`).
    tried_in_episode: u32,
    generation: u32,
    ended: bool,
    report: StepReport,
}

impl Cognition {
    /// A cognitive system for `stage` (1–3) with `memory` (grown to the stage's
    /// actions if it comes from an earlier stage).
    pub fn new(
        cfg: &CognitionConfig,
        stage: Stage,
        mut memory: ProceduralMemory,
        mode: Mode,
    ) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let actions = stage.actions();
        if memory.actions() > actions {
            return Err(ConfigError {
                key: "stage".into(),
                reason: format!(
                    "a memory with {} actions cannot be used in stage {stage}",
                    memory.actions()
                ),
            });
        }
        memory.grow(stage, actions);
        let goals = Goals {
            color: cfg.goal_color,
            distance: cfg.goal_distance,
            region: Region::Centre,
        };
        Ok(Self {
            cfg: cfg.clone(),
            stage,
            mode,
            actions,
            memory,
            rng: StdRng::seed_from_u64(0),
            epsilon: cfg.epsilon_start,
            t: 0,
            previous: None,
            no_salience_run: 0,
            fovea: Region::Centre,
            emphasis: None,
            goals,
            tried: vec![(0, 0); 1 << 16],
            tried_in_episode: 0,
            generation: 0,
            ended: false,
            report: StepReport {
                step: 0,
                state: 0,
                new_row: false,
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
    pub fn memory(&self) -> &ProceduralMemory {
        &self.memory
    }

    /// Hands the procedural memory back.
    pub fn into_memory(self) -> ProceduralMemory {
        self.memory
    }

    /// The stage.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// The emphasis in force (set by actions 15–17).
    pub fn emphasis(&self) -> Option<Emphasis> {
        self.emphasis
    }

    /// Volition's goals now.
    pub fn goals(&self) -> Goals {
        self.goals
    }

    /// Actions in this stage.
    pub fn actions(&self) -> usize {
        self.actions
    }

    /// Starts `episode` (1-based) of `episodes` with its own seed: ε is set from the
    /// schedule, the fovea returns to the centre and the emphasis is cleared.
    pub fn begin_episode(&mut self, episode: u32, episodes: u32, seed: u64) {
        self.rng = StdRng::seed_from_u64(seed);
        self.epsilon = match self.mode {
            Mode::Train => decision::epsilon(
                episode,
                episodes,
                self.cfg.epsilon_start,
                self.cfg.epsilon_end,
            ),
            Mode::Test => 0.0,
            Mode::Random => 1.0,
        };
        self.t = 0;
        self.previous = None;
        self.no_salience_run = 0;
        self.fovea = Region::Centre;
        self.emphasis = None;
        self.goals = Goals {
            color: self.cfg.goal_color,
            distance: self.cfg.goal_distance,
            region: Region::Centre,
        };
        self.generation = self.generation.wrapping_add(1).max(1);
        self.tried_in_episode = 0;
        self.ended = false;
    }

    /// Whether the episode has ended.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// One step: read the state, credit the previous action (and learn), check the
    /// episode's end, and choose the next action.
    pub fn step(&mut self, obs: &Observation<'_>) -> &StepReport {
        let s = state::encode(obs.salience);
        let new_row = match self.mode {
            Mode::Train => self
                .memory
                .recall_or_create(s, self.cfg.init_max, &mut self.rng),
            Mode::Test | Mode::Random => self.memory.row(s).is_none(),
        };
        let mut row = self.recall(s);
        if obs.winner.is_none() {
            self.no_salience_run += 1;
        } else {
            self.no_salience_run = 0;
        }
        let end = self.end(obs);
        let terms = self.credit(obs, new_row, end, s, &mut row);
        let (tried, curiosity) = self.curiosity(s);
        let (choice, command) = if end.is_some() {
            self.ended = true;
            (None, None)
        } else {
            let (choice, command) = self.choose(obs, s, &row, tried, curiosity);
            (Some(choice), Some(command))
        };
        self.report = StepReport {
            step: self.t,
            state: s,
            new_row,
            reward: terms,
            epsilon: self.epsilon,
            curiosity,
            choice,
            q_values: row,
            command,
            end,
        };
        self.t += 1;
        &self.report
    }

    /// Whether the curiosity drive acts: in training, in the stages that have it.
    fn curious(&self) -> bool {
        self.cfg.curiosity && self.mode.learns() && self.cfg.curiosity_mode != CuriosityMode::Off
    }

    /// The state's Q-row, padded to the largest action count (zeros when unseen).
    fn recall(&self, s: u16) -> [f32; MAX_ACTIONS] {
        let mut row = [0.0f32; MAX_ACTIONS];
        if let Some(r) = self.memory.row(s) {
            row[..self.actions].copy_from_slice(r);
        }
        row
    }

    /// Whether, and why, the episode ends at this step.
    fn end(&self, obs: &Observation<'_>) -> Option<EpisodeEnd> {
        if obs.fell {
            Some(EpisodeEnd::Fell)
        } else if obs.limit_exceeded && self.previous.is_some() && self.cfg.limits == LimitRule::End
        {
            Some(EpisodeEnd::JointLimit)
        } else if self.no_salience_run >= self.cfg.no_salience_limit {
            Some(EpisodeEnd::NoSalience)
        } else if self.t >= self.cfg.max_steps {
            Some(EpisodeEnd::MaxSteps)
        } else {
            None
        }
    }

    /// The reward of the previous action, and (training) its Q update; `row` is
    /// re-read when the update changed this very state.
    fn credit(
        &mut self,
        obs: &Observation<'_>,
        new_row: bool,
        end: Option<EpisodeEnd>,
        s: u16,
        row: &mut [f32; MAX_ACTIONS],
    ) -> RewardTerms {
        let mut terms = RewardTerms::default();
        let Some(p) = self.previous else {
            return terms;
        };
        let winner = obs.winner.map(|w| w.cell);
        let action = ActionId::from_index(p.action_index);
        terms.new_row = if new_row { 1.0 } else { 0.0 };
        terms.curiosity = p.bonus;
        if action.is_some_and(|a| {
            reward::actuator_on_winner(a, p.winner, winner, p.yaw, p.pitch, self.fovea)
        }) {
            terms.actuator = 1.0;
        }
        if self.cfg.volition
            && self.emphasis.is_some()
            && obs
                .top_down_at_winner
                .is_some_and(|v| v >= self.cfg.top_down_threshold)
        {
            terms.top_down = 1.0;
        }
        let failure = end.is_some_and(EpisodeEnd::is_failure);
        if failure {
            terms.penalty = self.cfg.penalty;
        }
        if self.mode.learns() {
            let next = (!failure).then_some(&row[..self.actions]);
            let (alpha, gamma) = (self.cfg.alpha, self.cfg.gamma);
            if let Some(q) = self.memory.row_mut(p.state) {
                learning::q_update(&mut q[p.action_index], terms.total(), next, alpha, gamma);
            }
            // The update may have changed this state's own row (s = s').
            *row = self.recall(s);
        }
        terms
    }

    /// The actions tried this episode (in `s`, or anywhere by the scope), and the
    /// curiosity drive's activation.
    fn curiosity(&self, s: u16) -> (u32, f32) {
        let tried = match (self.cfg.curiosity_scope, self.tried[s as usize]) {
            (CuriosityScope::Episode, _) => self.tried_in_episode,
            (CuriosityScope::State, (g, mask)) if g == self.generation => mask,
            (CuriosityScope::State, _) => 0,
        };
        let untried = self.actions - (tried & ((1u32 << self.actions) - 1)).count_ones() as usize;
        let c = if self.curious() {
            decision::curiosity(untried, self.actions)
        } else {
            0.0
        };
        (tried, c)
    }

    /// Decides the next action and applies it.
    fn choose(
        &mut self,
        obs: &Observation<'_>,
        s: u16,
        row: &[f32; MAX_ACTIONS],
        tried: u32,
        curiosity: f32,
    ) -> (Choice, Decision) {
        let mode = self.cfg.curiosity_mode;
        let (index, choice) = decision::decide(
            &row[..self.actions],
            self.epsilon,
            tried,
            self.curious() && mode == CuriosityMode::Choice,
            &mut self.rng,
        );
        let untried = tried & (1 << index) == 0;
        let bonus = if mode == CuriosityMode::Reward && untried {
            curiosity
        } else {
            0.0
        };
        self.mark_tried(s, index);
        let command = self.apply(index, obs.winner);
        self.previous = Some(Previous {
            state: s,
            action_index: index,
            winner: obs.winner.map(|w| w.cell),
            yaw: command.yaw_delta,
            pitch: command.pitch_delta,
            bonus,
        });
        (choice, command)
    }

    /// Records that action `index` was tried in `s` (and in this episode).
    fn mark_tried(&mut self, s: u16, index: usize) {
        let mask = match self.tried[s as usize] {
            (g, mask) if g == self.generation => mask,
            _ => 0,
        };
        self.tried[s as usize] = (self.generation, mask | (1 << index));
        self.tried_in_episode |= 1 << index;
    }

    /// The effect of an action, and volition's new goals.
    fn apply(&mut self, index: usize, winner: Option<WinnerInfo>) -> Decision {
        let action = ActionId::from_index(index).unwrap_or(ActionId::STAY);
        let step = self.cfg.neck_step;
        let (mut yaw, mut pitch) = (0.0, 0.0);
        let toward_yaw = |left: bool| if left { step } else { -step };
        let toward_pitch = |up: bool| if up { -step } else { step };
        match action.get() {
            2 => yaw = -step,
            3 => yaw = step,
            4 => pitch = -step,
            5 => pitch = step,
            6..=10 => self.fovea = Region::ALL[action.index() - 5],
            11 => yaw = winner.map_or(0.0, |w| toward_yaw(w.cell % 16 < 8)),
            12 => pitch = winner.map_or(0.0, |w| toward_pitch(w.cell / 16 < 8)),
            13 => {
                yaw = match self.fovea {
                    Region::TopLeft | Region::BottomLeft => step,
                    Region::TopRight | Region::BottomRight => -step,
                    Region::Centre => 0.0,
                }
            }
            14 => {
                pitch = match self.fovea {
                    Region::TopLeft | Region::TopRight => -step,
                    Region::BottomLeft | Region::BottomRight => step,
                    Region::Centre => 0.0,
                }
            }
            15 => self.emphasis = Some(Emphasis::Color),
            16 => self.emphasis = Some(Emphasis::Distance),
            17 => self.emphasis = Some(Emphasis::Region),
            _ => {}
        }
        if self.cfg.volition
            && self.cfg.goals == GoalSource::Winner
            && let Some(w) = winner
        {
            self.goals.region = if Region::Centre.contains_cell(w.cell) {
                Region::Centre
            } else {
                Region::quadrant_of_cell(w.cell)
            };
            if w.depth.is_finite() && w.depth > 0.0 {
                self.goals.distance = w.depth;
            }
            if w.moving {
                self.goals.color = w.color;
            }
        }
        Decision {
            action,
            yaw_delta: yaw,
            pitch_delta: pitch,
            fovea: self.fovea,
            emphasis: self.emphasis,
            goals: self.goals,
        }
    }
}
