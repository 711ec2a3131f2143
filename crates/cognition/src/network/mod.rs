//! The network learner: a procedural memory that is a multilayer perceptron
//! Q-function learnt by DQN, the alternative to the paper's Q-table.
//!
//! **Input** (275 values, [`features::features`]): the 256 salience cells L as given
//! (row-major), the state's 16 bits as 0/1 (bit 0 first), and the emphasis in force as
//! a one-hot of 3 (colour, distance, region; all zero for none). The map gives the
//! network what the 4×4 state throws away; the bits give it the table's own view;
//! the emphasis is the part of stage 3's situation the map does not show.
//!
//! **Network** ([`mlp`]): 275 → hidden layers (ReLU) → one linear output per action
//! of the stage (10, or 17 in stage 3). Weights come from a seeded `StdRng`, never
//! from candle's generator, so a seed fixes them.
//!
//! **Learning** ([`dqn`]): every transition goes into an experience replay (a ring,
//! [`replay`]); once it holds a minibatch, each step does one Adam update ([`adam`])
//! of the mean squared error between Q(s,a) and r + γ·max Q_target(s',·) on a
//! minibatch drawn uniformly with the agent's RNG, with no bootstrap after a
//! failure; the target network is a copy of the online one, taken every
//! `target_period` updates.
//!
//! **Seen states** ([`seen`]): as the table keeps rows, the network memory keeps the
//! states it has seen, each with the bitmask of actions tried in it, for the new-state
//! reward and the `memory` curiosity scope; `len` counts them.
//!
//! **File** ([`file`]): `.qnet`, the whole state, bit for bit.
//!
//! Tensor operations run on the CPU on shapes the network fixes when it is built or
//! loaded (a loaded file is checked first), so they cannot fail on any input; a
//! failure would be a bug in this module and panics with candle's error.

pub mod adam;
pub mod dqn;
pub mod features;
pub mod file;
pub mod mlp;
pub mod replay;
pub mod seen;

pub use dqn::{Hyperparameters, QNetwork};
pub use features::{INPUTS, features};

use crate::config::CognitionConfig;
use crate::learner::{Learner, LearnerEntry};
use crate::procedural::Transition;
use crate::{CELLS, MAX_ACTIONS};
use marta_vocab::{Emphasis, Stage};
use rand::rngs::StdRng;

/// The network in the registry of learners.
pub static NETWORK: LearnerEntry = LearnerEntry {
    name: "network",
    doc: "a multilayer perceptron over the salience map, learnt by DQN (ours)",
    magic: file::MAGIC,
    empty: |cfg, stage, seed| {
        let net = QNetwork::new(stage, stage.actions(), &cfg.network, cfg.gamma, seed);
        Box::new(net)
    },
    parse: |bytes, path| Ok(Box::new(QNetwork::from_bytes(bytes, path)?)),
};

impl Learner for QNetwork {
    fn entry(&self) -> &'static LearnerEntry {
        &NETWORK
    }

    fn boxed_clone(&self) -> Box<dyn Learner> {
        Box::new(self.clone())
    }

    fn stage(&self) -> Stage {
        self.stage
    }

    fn actions(&self) -> usize {
        QNetwork::actions(self)
    }

    fn len(&self) -> usize {
        self.seen.len()
    }

    fn reads_input(&self) -> bool {
        true
    }

    fn is_new(&self, state: u32) -> bool {
        !self.seen.contains(view(state))
    }

    fn create(&mut self, state: u32, _init_max: f32, _rng: &mut StdRng) -> bool {
        self.see(view(state))
    }

    fn recall(&self, _state: u32, input: &[f32]) -> Option<[f32; MAX_ACTIONS]> {
        let mut row = [0.0f32; MAX_ACTIONS];
        row[..QNetwork::actions(self)].copy_from_slice(&QNetwork::recall(self, input));
        Some(row)
    }

    fn q_values(&self, salience: &[f32; CELLS], emphasis: Option<Emphasis>) -> Vec<f32> {
        QNetwork::q_values(self, salience, emphasis)
    }

    fn tried(&self, state: u32) -> Option<u32> {
        self.seen.tried(view(state))
    }

    fn mark_tried(&mut self, state: u32, index: usize) {
        QNetwork::mark_tried(self, view(state), index);
    }

    /// The replay push and minibatch update; the network keeps its own γ.
    fn learn(&mut self, t: &Transition<'_>, _cfg: &CognitionConfig, rng: &mut StdRng) {
        let next = t.next.map(|(_, x)| x);
        QNetwork::learn(self, t.input, t.action, t.reward, next, rng);
    }

    fn grow(&mut self, stage: Stage, actions: usize) {
        QNetwork::grow(self, stage, actions);
    }

    fn to_bytes(&self) -> Vec<u8> {
        QNetwork::to_bytes(self)
    }
}

/// The value of a tensor operation on shapes the network fixed itself.
#[track_caller]
fn checked<T>(r: candle_core::Result<T>) -> T {
    match r {
        Ok(v) => v,
        Err(e) => panic!("a network tensor operation failed on its own shapes: {e}"),
    }
}

/// The state's view bits: the network runs stages 1–3 only (the agent refuses it a
/// stage with trace bits), whose states are 16 bits.
fn view(state: u32) -> u16 {
    state as u16
}
