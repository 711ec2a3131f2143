//! The procedural memory the agent learns with: whichever learner of the registry
//! ([`crate::learner`]) holds it, behind the operations the agent needs.

use crate::config::{CognitionConfig, CognitionConfigError};
use crate::learner::{Learner, LearnerKind};
use crate::memory::{self, MemoryError, ProceduralMemory};
use crate::{CELLS, MAX_ACTIONS};
use marta_vocab::{Emphasis, Stage};
use rand::rngs::StdRng;
use std::any::Any;
use std::path::Path;

/// A procedural memory: Q-rows per state, a Q-network over the salience map, or any
/// other learner of the registry.
#[derive(Debug)]
pub struct Memory(Box<dyn Learner>);

/// The previous step, as learning needs it.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// The state the action was chosen in.
    pub state: u32,
    /// The network input of that step (empty for the table).
    pub input: &'a [f32],
    /// The action index.
    pub action: usize,
    /// The whole reward it earned.
    pub reward: f32,
    /// What followed: the next state and its input, or `None` after a failure.
    pub next: Option<(u32, &'a [f32])>,
}

impl Clone for Memory {
    fn clone(&self) -> Self {
        Self(self.0.boxed_clone())
    }
}

impl<L: Learner> From<L> for Memory {
    fn from(learner: L) -> Self {
        Self(Box::new(learner))
    }
}

impl From<Box<dyn Learner>> for Memory {
    fn from(learner: Box<dyn Learner>) -> Self {
        Self(learner)
    }
}

impl PartialEq<ProceduralMemory> for Memory {
    fn eq(&self, other: &ProceduralMemory) -> bool {
        self.as_table() == Some(other)
    }
}

impl Memory {
    /// An empty memory of the learner `cfg` selects for `stage`; its random parts (a
    /// network's weights) are drawn from `seed`.
    pub fn empty(cfg: &CognitionConfig, stage: Stage, seed: u64) -> Self {
        Self((cfg.learner.entry().empty)(cfg, stage, seed))
    }

    /// Parses the file bytes of any learner, told apart by their magic; `path` only
    /// labels the errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, MemoryError> {
        let kind = LearnerKind::of_file(bytes).ok_or_else(|| MemoryError::BadMagic {
            path: path.to_path_buf(),
        })?;
        (kind.entry().parse)(bytes, path).map(Self)
    }

    /// Reads a memory file of any learner as it is.
    pub fn load(path: &Path) -> Result<Self, MemoryError> {
        Self::from_bytes(&memory::read_file(path)?, path)
    }

    /// Reads a memory file of any learner for use in `stage`: one from the same or an
    /// earlier stage, grown to stage 3's actions when it enters it.
    pub fn load_for_stage(path: &Path, stage: Stage) -> Result<Self, MemoryError> {
        let mut m = Self::load(path)?;
        memory::usable_in(path, m.stage(), stage)?;
        m.grow(stage, stage.actions());
        Ok(m)
    }

    /// An error unless this memory is of the learner `cognition.learner` asks for: a
    /// config for the network must not train a table unnoticed, nor the reverse.
    pub fn suits(&self, cfg: &CognitionConfig) -> Result<(), CognitionConfigError> {
        if self.kind() == cfg.learner {
            return Ok(());
        }
        let (is, wants) = (self.kind().name(), cfg.learner.name());
        Err(CognitionConfigError {
            key: "cognition.learner".into(),
            reason: format!("the memory given is a {is}, but the config asks for the {wants}"),
        })
    }

    /// Which learner this memory is.
    pub fn kind(&self) -> LearnerKind {
        self.0.entry().into()
    }

    /// The learner, if it is an `L`.
    pub fn downcast_ref<L: Learner>(&self) -> Option<&L> {
        let any: &dyn Any = &*self.0;
        any.downcast_ref()
    }

    /// The table, if this is one.
    pub fn as_table(&self) -> Option<&ProceduralMemory> {
        self.downcast_ref()
    }

    /// The table's row of `state`, if this is a table and the state was seen.
    pub fn row(&self, state: u32) -> Option<&[f32]> {
        self.as_table()?.row(state)
    }

    /// Whether recall needs the step's network input.
    pub fn reads_input(&self) -> bool {
        self.0.reads_input()
    }

    /// The stage it was last trained in.
    pub fn stage(&self) -> Stage {
        self.0.stage()
    }

    /// Q-values per state: the actions.
    pub fn actions(&self) -> usize {
        self.0.actions()
    }

    /// States seen (the table's rows).
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// No state seen yet.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Whether `state` has never been seen.
    pub fn is_new(&self, state: u32) -> bool {
        self.0.is_new(state)
    }

    /// Records `state` as seen, a new table row drawn as [`memory::fresh_values`]
    /// draws it; returns whether it was new.
    pub fn create(&mut self, state: u32, init_max: f32, rng: &mut StdRng) -> bool {
        self.0.create(state, init_max, rng)
    }

    /// The Q-values of `state` (its row, or the network's output for `input`),
    /// padded with zeros; `None` for a state the table has no row for.
    pub fn recall(&self, state: u32, input: &[f32]) -> Option<[f32; MAX_ACTIONS]> {
        self.0.recall(state, input)
    }

    /// The Q-values for a salience map and emphasis: the network's output, or the
    /// row of the map's state (zeros when unseen).
    pub fn q_values(&self, salience: &[f32; CELLS], emphasis: Option<Emphasis>) -> Vec<f32> {
        self.0.q_values(salience, emphasis)
    }

    /// The bitmask of the actions tried in `state`, if seen.
    pub fn tried(&self, state: u32) -> Option<u32> {
        self.0.tried(state)
    }

    /// Records that action `index` was tried in `state`.
    pub fn mark_tried(&mut self, state: u32, index: usize) {
        self.0.mark_tried(state, index);
    }

    /// Learns from `t`: the table's one-step Q update with α and γ of `cfg`, or the
    /// network's replay push and minibatch update (drawn from `rng`).
    pub fn learn(&mut self, t: &Transition<'_>, cfg: &CognitionConfig, rng: &mut StdRng) {
        self.0.learn(t, cfg, rng);
    }

    /// Moves the memory to a later stage with `actions` actions; the new actions
    /// start at 0 and everything learnt is kept.
    pub fn grow(&mut self, stage: Stage, actions: usize) {
        self.0.grow(stage, actions);
    }

    /// Writes the memory's file atomically.
    pub fn save(&self, path: &Path) -> Result<(), MemoryError> {
        Ok(marta_runtime::file::write_atomic(path, &self.to_bytes())?)
    }

    /// The file bytes, by its learner.
    pub fn to_bytes(&self) -> Vec<u8> {
        self.0.to_bytes()
    }
}

/// A fresh Q-row as test mode draws one for a state the table has never seen.
pub(crate) fn fresh_row(actions: usize, init_max: f32, rng: &mut StdRng) -> [f32; MAX_ACTIONS] {
    let mut row = [0.0f32; MAX_ACTIONS];
    row.iter_mut()
        .zip(memory::fresh_values(actions, init_max, rng))
        .for_each(|(v, f)| *v = f);
    row
}
