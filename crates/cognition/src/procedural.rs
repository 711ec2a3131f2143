//! The procedural memory the agent learns with: the paper's Q-table or the DQN
//! network, behind the operations the agent needs.

use crate::config::{CognitionConfig, CognitionConfigError, LearnerKind};
use crate::learning;
use crate::memory::{self, MemoryError, ProceduralMemory};
use crate::network::{self, QNetwork};
use crate::{CELLS, MAX_ACTIONS};
use marta_vocab::{Emphasis, Stage};
use rand::rngs::StdRng;
use std::path::Path;

/// A procedural memory: Q-rows per state, or a Q-network over the salience map.
#[derive(Debug, Clone)]
pub enum Memory {
    /// One Q-row per state seen (the paper).
    Table(ProceduralMemory),
    /// A multilayer perceptron learnt by DQN (boxed: it is the larger by far).
    Network(Box<QNetwork>),
}

/// The previous step, as learning needs it.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// The state the action was chosen in.
    pub state: u16,
    /// The network input of that step (empty for the table).
    pub input: &'a [f32],
    /// The action index.
    pub action: usize,
    /// The whole reward it earned.
    pub reward: f32,
    /// What followed: the next state and its input, or `None` after a failure.
    pub next: Option<(u16, &'a [f32])>,
}

impl From<ProceduralMemory> for Memory {
    fn from(m: ProceduralMemory) -> Self {
        Memory::Table(m)
    }
}

impl From<QNetwork> for Memory {
    fn from(n: QNetwork) -> Self {
        Memory::Network(Box::new(n))
    }
}

impl PartialEq<ProceduralMemory> for Memory {
    fn eq(&self, other: &ProceduralMemory) -> bool {
        self.as_table() == Some(other)
    }
}

impl Memory {
    /// An empty memory of the learner `cfg` selects for `stage`; a network's
    /// weights are drawn from `seed`.
    pub fn empty(cfg: &CognitionConfig, stage: Stage, seed: u64) -> Self {
        match cfg.learner {
            LearnerKind::Table => ProceduralMemory::new(stage, stage.actions()).into(),
            LearnerKind::Network => {
                QNetwork::new(stage, stage.actions(), &cfg.network, cfg.gamma, seed).into()
            }
        }
    }

    /// Parses a table's or a network's file bytes, told apart by the magic; `path`
    /// only labels the errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, MemoryError> {
        if bytes.starts_with(network::file::MAGIC) {
            QNetwork::from_bytes(bytes, path).map(Memory::from)
        } else {
            ProceduralMemory::from_bytes(bytes, path).map(Memory::Table)
        }
    }

    /// Reads a memory file of either kind as it is.
    pub fn load(path: &Path) -> Result<Self, MemoryError> {
        Self::from_bytes(&memory::read_file(path)?, path)
    }

    /// Reads a memory file of either kind for use in `stage`: one from the same or an
    /// earlier stage, grown to stage 3's actions when it enters it.
    pub fn load_for_stage(path: &Path, stage: Stage) -> Result<Self, MemoryError> {
        let mut m = Self::load(path)?;
        memory::usable_in(path, m.stage(), stage)?;
        m.grow(stage, stage.actions());
        Ok(m)
    }

    /// An error unless this memory is of the kind `cognition.learner` asks for: a
    /// config for the network must not train a table unnoticed, nor the reverse.
    pub fn suits(&self, cfg: &CognitionConfig) -> Result<(), CognitionConfigError> {
        if self.kind() == cfg.learner {
            return Ok(());
        }
        let (is, wants) = match self.kind() {
            LearnerKind::Network => ("a network", "table"),
            LearnerKind::Table => ("a table", "network"),
        };
        Err(CognitionConfigError {
            key: "cognition.learner".into(),
            reason: format!("the memory given is {is}, but the config asks for the {wants}"),
        })
    }

    /// Which learner this memory is.
    pub fn kind(&self) -> LearnerKind {
        match self {
            Memory::Table(_) => LearnerKind::Table,
            Memory::Network(_) => LearnerKind::Network,
        }
    }

    /// The table, if this is one.
    pub fn as_table(&self) -> Option<&ProceduralMemory> {
        match self {
            Memory::Table(m) => Some(m),
            Memory::Network(_) => None,
        }
    }

    /// The network, if this is one.
    pub fn as_network(&self) -> Option<&QNetwork> {
        match self {
            Memory::Table(_) => None,
            Memory::Network(n) => Some(n),
        }
    }

    /// The table's row of `state`, if this is a table and the state was seen.
    pub fn row(&self, state: u16) -> Option<&[f32]> {
        self.as_table()?.row(state)
    }

    /// Whether recall needs the step's network input.
    pub fn reads_input(&self) -> bool {
        matches!(self, Memory::Network(_))
    }

    /// The stage it was last trained in.
    pub fn stage(&self) -> Stage {
        match self {
            Memory::Table(m) => m.stage(),
            Memory::Network(n) => n.stage(),
        }
    }

    /// Q-values per state: the actions.
    pub fn actions(&self) -> usize {
        match self {
            Memory::Table(m) => m.actions(),
            Memory::Network(n) => n.actions(),
        }
    }

    /// States seen (the table's rows).
    pub fn len(&self) -> usize {
        match self {
            Memory::Table(m) => m.len(),
            Memory::Network(n) => n.len(),
        }
    }

    /// No state seen yet.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `state` has never been seen.
    pub fn is_new(&self, state: u16) -> bool {
        match self {
            Memory::Table(m) => m.row(state).is_none(),
            Memory::Network(n) => !n.seen().contains(state),
        }
    }

    /// Records `state` as seen, a new table row drawn as [`memory::fresh_values`]
    /// draws it; returns whether it was new.
    pub fn create(&mut self, state: u16, init_max: f32, rng: &mut StdRng) -> bool {
        match self {
            Memory::Table(m) => m.recall_or_create(state, init_max, rng),
            Memory::Network(n) => n.see(state),
        }
    }

    /// The Q-values of `state` (its row, or the network's output for `input`),
    /// padded with zeros; `None` for a state the table has no row for.
    pub fn recall(&self, state: u16, input: &[f32]) -> Option<[f32; MAX_ACTIONS]> {
        let mut row = [0.0f32; MAX_ACTIONS];
        match self {
            Memory::Table(m) => row[..m.actions()].copy_from_slice(m.row(state)?),
            Memory::Network(n) => row[..n.actions()].copy_from_slice(&n.recall(input)),
        }
        Some(row)
    }

    /// The Q-values for a salience map and emphasis: the network's output, or the
    /// row of the map's state (zeros when unseen).
    pub fn q_values(&self, salience: &[f32; CELLS], emphasis: Option<Emphasis>) -> Vec<f32> {
        match self {
            Memory::Table(m) => m
                .row(crate::state::encode(salience))
                .map_or_else(|| vec![0.0; m.actions()], <[f32]>::to_vec),
            Memory::Network(n) => n.q_values(salience, emphasis),
        }
    }

    /// The bitmask of the actions tried in `state`, if seen.
    pub fn tried(&self, state: u16) -> Option<u32> {
        match self {
            Memory::Table(m) => m.tried(state),
            Memory::Network(n) => n.seen().tried(state),
        }
    }

    /// Records that action `index` was tried in `state`.
    pub fn mark_tried(&mut self, state: u16, index: usize) {
        match self {
            Memory::Table(m) => m.mark_tried(state, index),
            Memory::Network(n) => n.mark_tried(state, index),
        }
    }

    /// Learns from `t`: the table's one-step Q update with α and γ of `cfg`, or the
    /// network's replay push and minibatch update (drawn from `rng`).
    pub fn learn(&mut self, t: &Transition<'_>, cfg: &CognitionConfig, rng: &mut StdRng) {
        match self {
            Memory::Table(m) => {
                // The next row as it was before this update (it may be the same row).
                let next = t.next.map(|(s, _)| {
                    let mut row = [0.0f32; MAX_ACTIONS];
                    if let Some(r) = m.row(s) {
                        row[..r.len()].copy_from_slice(r);
                    }
                    row
                });
                let n = m.actions();
                if let Some(q) = m.row_mut(t.state) {
                    let next = next.as_ref().map(|r| &r[..n]);
                    learning::q_update(&mut q[t.action], t.reward, next, cfg.alpha, cfg.gamma);
                }
            }
            Memory::Network(net) => {
                net.learn(t.input, t.action, t.reward, t.next.map(|(_, x)| x), rng);
            }
        }
    }

    /// Moves the memory to a later stage with `actions` actions; the new actions
    /// start at 0 and everything learnt is kept.
    pub fn grow(&mut self, stage: Stage, actions: usize) {
        match self {
            Memory::Table(m) => m.grow(stage, actions),
            Memory::Network(n) => n.grow(stage, actions),
        }
    }

    /// Writes the memory atomically (`.qmem` or `.qnet` bytes by its kind).
    pub fn save(&self, path: &Path) -> Result<(), MemoryError> {
        match self {
            Memory::Table(m) => m.save(path),
            Memory::Network(n) => n.save(path),
        }
    }

    /// The file bytes, by its kind.
    pub fn to_bytes(&self) -> Vec<u8> {
        match self {
            Memory::Table(m) => m.to_bytes(),
            Memory::Network(n) => n.to_bytes(),
        }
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
