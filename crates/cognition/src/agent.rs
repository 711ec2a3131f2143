//! The learner: working memory (the state), procedural memory (recall and new rows),
//! the decision maker with the curiosity drive, and Q-learning. It completes the
//! world's reward terms with its own (a new row, the curiosity bonus) and learns from
//! their sum. The procedural memory is the Q-table or the DQN network ([`Memory`]);
//! the decision and the rewards are the same for both.

use crate::config::{CognitionConfig, CuriosityMode, CuriosityScope};
use crate::decision;
use crate::network;
use crate::procedural::{self, Memory, Transition};
use crate::reward::RewardTerms;
use crate::state;
use crate::{CELLS, CognitionConfigError, MAX_ACTIONS, Mode};
use marta_vocab::{ActionId, Choice, Emphasis, EpisodeEnd, Stage, Term};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// What the learner did in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Act {
    /// The state read off the salience map.
    pub state: u32,
    /// The state had no row yet (one was created in training).
    pub new_row: bool,
    /// The reward credited to the previous action: the world's terms and the learner's.
    pub reward: RewardTerms,
    /// ε this episode.
    pub epsilon: f32,
    /// The curiosity drive's activation in this state.
    pub curiosity: f32,
    /// The recalled Q-row (the first `actions` entries), after this step's update.
    pub q_values: [f32; MAX_ACTIONS],
    /// The chosen action and how it was chosen; `None` once the episode has ended.
    pub choice: Option<(ActionId, Choice)>,
}

#[derive(Debug, Clone, Copy)]
struct Previous {
    state: u32,
    action_index: usize,
    /// The curiosity reward the action earned (`curiosity_mode = reward`).
    bonus: f32,
}

/// The learner of one stage.
pub struct Agent {
    cfg: CognitionConfig,
    mode: Mode,
    actions: usize,
    memory: Memory,
    rng: StdRng,
    epsilon: f32,
    previous: Option<Previous>,
    /// The network input of the previous step (empty with the table).
    previous_input: Vec<f32>,
    /// Per state: (episode generation, bitmask of actions tried).
    tried: Vec<(u32, u32)>,
    /// The actions tried anywhere this episode (`curiosity_scope = episode`).
    tried_in_episode: u32,
    generation: u32,
}

impl Agent {
    /// A learner for `stage` with `memory`, a table or a network (grown to the
    /// stage's actions if it comes from an earlier stage).
    pub fn new(
        cfg: &CognitionConfig,
        stage: Stage,
        memory: impl Into<Memory>,
        mode: Mode,
    ) -> Result<Self, CognitionConfigError> {
        cfg.validate()?;
        let mut memory = memory.into();
        memory.suits(cfg)?;
        let actions = stage.actions();
        if memory.actions() > actions {
            return Err(CognitionConfigError {
                key: "stage".into(),
                reason: format!(
                    "a memory with {} actions cannot be used in stage {stage}",
                    memory.actions()
                ),
            });
        }
        if stage.has_trace() && memory.reads_input() {
            return Err(CognitionConfigError {
                key: "cognition.learner".into(),
                reason: format!(
                    "the {} learner reads the salience map, which has no trace bits; stage {stage} needs the table",
                    memory.kind().name()
                ),
            });
        }
        memory.grow(stage, actions);
        Ok(Self {
            cfg: cfg.clone(),
            mode,
            actions,
            memory,
            rng: StdRng::seed_from_u64(0),
            epsilon: cfg.epsilon_start,
            previous: None,
            previous_input: Vec::new(),
            tried: vec![(0, 0); if stage.has_trace() { 1 << 18 } else { 1 << 16 }],
            tried_in_episode: 0,
            generation: 0,
        })
    }

    /// The procedural memory.
    pub fn memory(&self) -> &Memory {
        &self.memory
    }

    /// Hands the procedural memory back.
    pub fn into_memory(self) -> Memory {
        self.memory
    }

    /// Actions in this stage.
    pub fn actions(&self) -> usize {
        self.actions
    }

    /// The mode (training, test or random).
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Starts `episode` (1-based) of `episodes` with its own seed: ε is set from the
    /// schedule and nothing counts as tried.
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
        self.previous = None;
        self.generation = self.generation.wrapping_add(1).max(1);
        self.tried_in_episode = 0;
    }

    /// One step with no emphasis in force: see [`Agent::step_with_emphasis`].
    pub fn step(
        &mut self,
        salience: &[f32; CELLS],
        terms: RewardTerms,
        end: Option<EpisodeEnd>,
    ) -> Act {
        self.step_with_emphasis(salience, None, terms, end)
    }

    /// One step: read the state, credit the previous action with the world's `terms`
    /// and the learner's own (and learn), and, unless the episode `end`s, choose.
    /// `emphasis` (the one in force) is part of the network's input; the table
    /// ignores it.
    pub fn step_with_emphasis(
        &mut self,
        salience: &[f32; CELLS],
        emphasis: Option<Emphasis>,
        terms: RewardTerms,
        end: Option<EpisodeEnd>,
    ) -> Act {
        self.step_in(salience, 0, emphasis, terms, end)
    }

    /// [`Agent::step_with_emphasis`] in a state that also has working memory's
    /// `trace` bits (stage 4's; 0 before).
    pub fn step_in(
        &mut self,
        salience: &[f32; CELLS],
        trace: u32,
        emphasis: Option<Emphasis>,
        terms: RewardTerms,
        end: Option<EpisodeEnd>,
    ) -> Act {
        let view = state::encode(salience);
        let s = u32::from(view) | trace;
        // Only the network reads the map itself; the table's step stays allocation-free.
        let input = if self.memory.reads_input() {
            network::features(salience, view, emphasis)
        } else {
            Vec::new()
        };
        let new_row = match self.mode {
            Mode::Train => self.memory.create(s, self.cfg.init_max, &mut self.rng),
            Mode::Test | Mode::Random => self.memory.is_new(s),
        };
        let reward = self.credit(terms, new_row, end, s, &input);
        let row = self.recall(s, &input);
        let (tried, curiosity) = self.curiosity(s);
        let choice = match end {
            Some(_) => None,
            None => Some(self.choose(s, &row, tried, curiosity, input)),
        };
        Act {
            state: s,
            new_row,
            reward,
            epsilon: self.epsilon,
            curiosity,
            q_values: row,
            choice,
        }
    }

    /// Whether the curiosity drive acts: in training, in the stages that have it.
    fn curious(&self) -> bool {
        self.cfg.curiosity && self.mode.learns() && self.cfg.curiosity_mode != CuriosityMode::Off
    }

    /// The state's Q-values after this step's learning, padded to the largest action
    /// count. A state the table has no row for reads zeros, except in test mode,
    /// which acts on it through a fresh row drawn as training draws one and never
    /// stores it; the network answers for every state (it generalises).
    fn recall(&mut self, s: u32, input: &[f32]) -> [f32; MAX_ACTIONS] {
        match self.memory.recall(s, input) {
            Some(row) => row,
            None if self.mode == Mode::Test => {
                procedural::fresh_row(self.actions, self.cfg.init_max, &mut self.rng)
            }
            None => [0.0; MAX_ACTIONS],
        }
    }

    /// The whole reward of the previous action, and (training) what the memory
    /// learns from it.
    fn credit(
        &mut self,
        world: RewardTerms,
        new_row: bool,
        end: Option<EpisodeEnd>,
        s: u32,
        input: &[f32],
    ) -> RewardTerms {
        let Some(p) = self.previous else {
            return RewardTerms::default();
        };
        let mut terms = world;
        terms[Term::NewRow] = if new_row { 1.0 } else { 0.0 };
        terms[Term::Curiosity] = p.bonus;
        if self.mode.learns() {
            let failure = end.is_some_and(EpisodeEnd::is_failure);
            let t = Transition {
                state: p.state,
                input: &self.previous_input,
                action: p.action_index,
                reward: terms.total(),
                next: (!failure).then_some((s, input)),
            };
            self.memory.learn(&t, &self.cfg, &mut self.rng);
        }
        terms
    }

    /// The actions already tried (anywhere this episode, in `s` this episode, or in
    /// `s` since its row was made, by the scope), and the curiosity drive's activation.
    fn curiosity(&self, s: u32) -> (u32, f32) {
        let tried = match (self.cfg.curiosity_scope, self.tried[s as usize]) {
            (CuriosityScope::Episode, _) => self.tried_in_episode,
            (CuriosityScope::State, (g, mask)) if g == self.generation => mask,
            (CuriosityScope::State, _) => 0,
            (CuriosityScope::Memory, _) => self.memory.tried(s).unwrap_or(0),
        };
        let untried = self.actions - (tried & ((1u32 << self.actions) - 1)).count_ones() as usize;
        let c = if self.curious() {
            decision::curiosity(untried, self.actions)
        } else {
            0.0
        };
        (tried, c)
    }

    /// Decides the next action and remembers it for the next step's credit.
    fn choose(
        &mut self,
        s: u32,
        row: &[f32; MAX_ACTIONS],
        tried: u32,
        curiosity: f32,
        input: Vec<f32>,
    ) -> (ActionId, Choice) {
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
        self.previous = Some(Previous {
            state: s,
            action_index: index,
            bonus,
        });
        self.previous_input = input;
        (
            ActionId::from_index(index).unwrap_or(ActionId::STAY),
            choice,
        )
    }

    /// Records that action `index` was tried in `s` (in this episode, and in the
    /// memory's row when the memory learns).
    fn mark_tried(&mut self, s: u32, index: usize) {
        let mask = match self.tried[s as usize] {
            (g, mask) if g == self.generation => mask,
            _ => 0,
        };
        self.tried[s as usize] = (self.generation, mask | (1 << index));
        self.tried_in_episode |= 1 << index;
        if self.mode.learns() {
            self.memory.mark_tried(s, index);
        }
    }
}
