//! The learner: working memory (the state), procedural memory (recall and new rows),
//! the decision maker with the curiosity drive, and Q-learning. It completes the
//! world's reward terms with its own (a new row, the curiosity bonus) and learns from
//! their sum.

use crate::config::{CognitionConfig, CuriosityMode, CuriosityScope};
use crate::decision;
use crate::learning;
use crate::memory::{self, ProceduralMemory};
use crate::reward::RewardTerms;
use crate::state;
use crate::{CELLS, CognitionConfigError, MAX_ACTIONS, Mode};
use marta_vocab::{ActionId, Choice, EpisodeEnd, Stage};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// What the learner did in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Act {
    /// The state read off the salience map.
    pub state: u16,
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
    state: u16,
    action_index: usize,
    /// The curiosity reward the action earned (`curiosity_mode = reward`).
    bonus: f32,
}

/// The learner of one stage.
pub struct Agent {
    cfg: CognitionConfig,
    mode: Mode,
    actions: usize,
    memory: ProceduralMemory,
    rng: StdRng,
    epsilon: f32,
    previous: Option<Previous>,
    /// Per state: (episode generation, bitmask of actions tried).
    tried: Vec<(u32, u32)>,
    /// The actions tried anywhere this episode (`curiosity_scope = episode`).
    tried_in_episode: u32,
    generation: u32,
}

impl Agent {
    /// A learner for `stage` with `memory` (grown to the stage's actions if it comes
    /// from an earlier stage).
    pub fn new(
        cfg: &CognitionConfig,
        stage: Stage,
        mut memory: ProceduralMemory,
        mode: Mode,
    ) -> Result<Self, CognitionConfigError> {
        cfg.validate()?;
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
        memory.grow(stage, actions);
        Ok(Self {
            cfg: cfg.clone(),
            mode,
            actions,
            memory,
            rng: StdRng::seed_from_u64(0),
            epsilon: cfg.epsilon_start,
            previous: None,
            tried: vec![(0, 0); 1 << 16],
            tried_in_episode: 0,
            generation: 0,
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

    /// One step: read the state, credit the previous action with the world's `terms`
    /// and the learner's own (and learn), and, unless the episode `end`s, choose.
    pub fn step(
        &mut self,
        salience: &[f32; CELLS],
        terms: RewardTerms,
        end: Option<EpisodeEnd>,
    ) -> Act {
        let s = state::encode(salience);
        let new_row = match self.mode {
            Mode::Train => self
                .memory
                .recall_or_create(s, self.cfg.init_max, &mut self.rng),
            Mode::Test | Mode::Random => self.memory.row(s).is_none(),
        };
        let mut row = self.recall(s);
        if new_row && self.mode == Mode::Test {
            // Test mode acts on an unseen state through a fresh row, drawn as training
            // draws one, that is never stored.
            let fresh = memory::fresh_values(self.actions, self.cfg.init_max, &mut self.rng);
            row.iter_mut().zip(fresh).for_each(|(v, f)| *v = f);
        }
        let reward = self.credit(terms, new_row, end, s, &mut row);
        let (tried, curiosity) = self.curiosity(s);
        let choice = match end {
            Some(_) => None,
            None => Some(self.choose(s, &row, tried, curiosity)),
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

    /// The state's Q-row, padded to the largest action count (zeros when unseen).
    fn recall(&self, s: u16) -> [f32; MAX_ACTIONS] {
        let mut row = [0.0f32; MAX_ACTIONS];
        if let Some(r) = self.memory.row(s) {
            row[..self.actions].copy_from_slice(r);
        }
        row
    }

    /// The whole reward of the previous action, and (training) its Q update; `row`
    /// is re-read when the update changed this very state.
    fn credit(
        &mut self,
        world: RewardTerms,
        new_row: bool,
        end: Option<EpisodeEnd>,
        s: u16,
        row: &mut [f32; MAX_ACTIONS],
    ) -> RewardTerms {
        let Some(p) = self.previous else {
            return RewardTerms::default();
        };
        let terms = RewardTerms {
            new_row: if new_row { 1.0 } else { 0.0 },
            curiosity: p.bonus,
            ..world
        };
        if self.mode.learns() {
            let failure = end.is_some_and(EpisodeEnd::is_failure);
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

    /// The actions already tried (anywhere this episode, in `s` this episode, or in
    /// `s` since its row was made, by the scope), and the curiosity drive's activation.
    fn curiosity(&self, s: u16) -> (u32, f32) {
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
        s: u16,
        row: &[f32; MAX_ACTIONS],
        tried: u32,
        curiosity: f32,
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
        (
            ActionId::from_index(index).unwrap_or(ActionId::STAY),
            choice,
        )
    }

    /// Records that action `index` was tried in `s` (in this episode, and in the
    /// memory's row when the memory learns).
    fn mark_tried(&mut self, s: u16, index: usize) {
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
