//! The network memory and its learning: DQN with experience replay and a target
//! network.

use super::adam::Adam;
use super::checked;
use super::features::{INPUTS, features};
use super::mlp::Mlp;
use super::replay::Replay;
use super::seen::SeenStates;
use crate::config::NetworkConfig;
use crate::{CELLS, state};
use candle_core::{Device, Tensor, Var};
use marta_vocab::{Emphasis, Stage};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// The hyperparameters a network is built and trained with, kept in its file.
#[derive(Debug, Clone, PartialEq)]
pub struct Hyperparameters {
    /// Replay capacity, transitions.
    pub replay: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Learning steps between target-network updates.
    pub target_period: u64,
    /// Adam's learning rate.
    pub learning_rate: f32,
    /// Discount γ.
    pub gamma: f32,
}

impl Hyperparameters {
    /// The hyperparameters of `cfg` with discount `gamma`.
    pub fn from_config(cfg: &NetworkConfig, gamma: f32) -> Self {
        Self {
            replay: cfg.replay as usize,
            batch: cfg.batch as usize,
            target_period: u64::from(cfg.target_period),
            learning_rate: cfg.learning_rate,
            gamma,
        }
    }
}

/// A Q-function network learnt by DQN, with the seen states the reward and the
/// curiosity drive need. Its whole state (both networks, Adam, the counters, the
/// replay) is saved, so a loaded network trains on exactly as the saved one would.
#[derive(Debug, Clone)]
pub struct QNetwork {
    pub(super) stage: Stage,
    pub(super) hyper: Hyperparameters,
    pub(super) online: Mlp,
    pub(super) target: Mlp,
    pub(super) adam: Adam,
    /// Minibatch updates so far (Adam's step count, and the target network's clock).
    pub(super) steps: u64,
    pub(super) replay: Replay,
    pub(super) seen: SeenStates,
}

impl QNetwork {
    /// A fresh network for `stage` with `actions` outputs and the hidden layers and
    /// hyperparameters of `cfg` (discount `gamma`), its weights drawn from a `StdRng`
    /// seeded with `seed`; the target network starts as a copy.
    pub fn new(stage: Stage, actions: usize, cfg: &NetworkConfig, gamma: f32, seed: u64) -> Self {
        let sizes: Vec<usize> = std::iter::once(INPUTS)
            .chain(cfg.hidden.iter().map(|&h| h as usize))
            .chain(std::iter::once(actions))
            .collect();
        let online = checked(Mlp::new(&sizes, &mut StdRng::seed_from_u64(seed)));
        let hyper = Hyperparameters::from_config(cfg, gamma);
        Self {
            stage,
            replay: Replay::new(hyper.replay, INPUTS),
            hyper,
            target: online.clone(),
            adam: checked(Adam::new(&sizes)),
            online,
            steps: 0,
            seen: SeenStates::default(),
        }
    }

    /// The stage it was last trained in.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Outputs: one Q-value per action.
    pub fn actions(&self) -> usize {
        self.online.sizes()[self.online.sizes().len() - 1]
    }

    /// Layer sizes, inputs first.
    pub fn sizes(&self) -> &[usize] {
        self.online.sizes()
    }

    /// The hyperparameters.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyper
    }

    /// Minibatch updates so far.
    pub fn learning_steps(&self) -> u64 {
        self.steps
    }

    /// The experience replay.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// The seen states with their tried actions.
    pub fn seen(&self) -> &SeenStates {
        &self.seen
    }

    /// States seen.
    pub fn len(&self) -> usize {
        self.seen.len()
    }

    /// No state seen yet.
    pub fn is_empty(&self) -> bool {
        self.seen.is_empty()
    }

    /// Records `state` as seen; returns whether it was new.
    pub fn see(&mut self, state: u16) -> bool {
        self.seen.insert(state, 0)
    }

    /// Records that action `index` was tried in `state` (an unseen state is left alone).
    pub fn mark_tried(&mut self, state: u16, index: usize) {
        self.seen.mark_tried(state, index);
    }

    /// The target network's parameters, flat.
    pub fn target_weights(&self) -> Vec<f32> {
        checked(self.target.flat())
    }

    /// The online network's parameters, flat (see [`Mlp::flat`]).
    pub fn online_weights(&self) -> Vec<f32> {
        checked(self.online.flat())
    }

    /// The Q-values of one input (see [`features`]).
    ///
    /// # Panics
    /// If `input` does not hold [`INPUTS`] values (a caller's bug, not data).
    pub fn recall(&self, input: &[f32]) -> Vec<f32> {
        assert_eq!(input.len(), INPUTS, "a network input has {INPUTS} values");
        let x = checked(Tensor::from_slice(input, (1, INPUTS), &Device::Cpu));
        checked(
            self.online
                .forward(&x)
                .and_then(|q| q.flatten_all()?.to_vec1()),
        )
    }

    /// The Q-values for a salience map and emphasis (the state is read off the map).
    pub fn q_values(&self, salience: &[f32; CELLS], emphasis: Option<Emphasis>) -> Vec<f32> {
        self.recall(&features(salience, state::encode(salience), emphasis))
    }

    /// Stores a transition (`next` is `None` after a failure) and, once the replay
    /// holds a minibatch, does one update on a minibatch drawn from `rng`.
    ///
    /// # Panics
    /// If an input does not hold [`INPUTS`] values or `action` is not one of the
    /// network's (a caller's bug, not data).
    pub fn learn(
        &mut self,
        input: &[f32],
        action: usize,
        reward: f32,
        next: Option<&[f32]>,
        rng: &mut StdRng,
    ) {
        let sizes_ok = input.len() == INPUTS && next.is_none_or(|x| x.len() == INPUTS);
        assert!(sizes_ok, "a network input has {INPUTS} values");
        assert!(
            action < self.actions(),
            "action index {action} out of range"
        );
        self.replay.push(input, action as u32, reward, next);
        if self.replay.len() >= self.hyper.batch {
            checked(self.update(rng));
        }
    }

    /// One minibatch update: MSE between Q(s,a) and r + γ·max Q_target(s',·), Adam,
    /// and the target network copied every `target_period` updates.
    fn update(&mut self, rng: &mut StdRng) -> candle_core::Result<()> {
        let n = self.hyper.batch;
        let b = self.replay.sample(n, rng);
        let cpu = &Device::Cpu;
        let next = Tensor::from_vec(b.next_states, (n, INPUTS), cpu)?;
        let best = self.target.forward(&next)?.max(1)?;
        let go_on = Tensor::from_vec(b.go_on, n, cpu)?;
        let bootstrap = (best * go_on)?.affine(self.hyper.gamma.into(), 0.0)?;
        let y = (Tensor::from_vec(b.rewards, n, cpu)? + bootstrap)?.detach();
        let vars = self
            .online
            .params()
            .iter()
            .map(Var::from_tensor)
            .collect::<candle_core::Result<Vec<_>>>()?;
        let params: Vec<Tensor> = vars.iter().map(|v| v.as_tensor().clone()).collect();
        let x = Tensor::from_vec(b.states, (n, INPUTS), cpu)?;
        let q = super::mlp::forward(&params, &x)?;
        let chosen = Tensor::from_vec(one_hot(&b.actions, self.actions()), q.shape(), cpu)?;
        let q_a = (q * chosen)?.sum(1)?;
        let loss = (q_a - y)?.sqr()?.mean_all()?;
        let grads = loss.backward()?;
        let grads = params
            .iter()
            .map(|p| grads.get(p).cloned().map_or_else(|| p.zeros_like(), Ok))
            .collect::<candle_core::Result<Vec<_>>>()?;
        self.steps += 1;
        let fresh = self
            .adam
            .step(&params, &grads, self.steps, self.hyper.learning_rate)?;
        let fresh = fresh.into_iter().map(|t| t.detach()).collect();
        self.online = self.online.with_params(fresh);
        if self.steps.is_multiple_of(self.hyper.target_period) {
            self.target = self.online.clone();
        }
        Ok(())
    }

    /// Moves the network to a later stage, widening the output layer (online and
    /// target) and Adam's moments to `actions`; the new actions' weights, biases and
    /// moments start at zero, so every old output is unchanged and each new one is 0.
    pub fn grow(&mut self, stage: Stage, actions: usize) {
        self.stage = stage;
        checked(self.online.grow_outputs(actions));
        checked(self.target.grow_outputs(actions));
        checked(self.adam.grow_outputs(actions));
    }
}

/// `[actions.len(), width]` row-major with a 1 at each chosen action.
fn one_hot(actions: &[u32], width: usize) -> Vec<f32> {
    let mut v = vec![0.0; actions.len() * width];
    for (i, &a) in actions.iter().enumerate() {
        v[i * width + a as usize] = 1.0;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trained() -> QNetwork {
        let cfg = NetworkConfig {
            batch: 4,
            target_period: 3,
            hidden: vec![8],
            ..Default::default()
        };
        let mut n = QNetwork::new(Stage::Two, 10, &cfg, 0.99, 1);
        let mut rng = StdRng::seed_from_u64(2);
        let x: Vec<f32> = (0..INPUTS).map(|i| (i % 7) as f32 / 7.0).collect();
        for k in 0..10 {
            n.learn(&x, k % 10, 1.0, Some(&x), &mut rng);
        }
        n
    }

    /// Regression: Adam's moments kept the gradients' graph, so each update chained to
    /// the last; after a 200-episode stage the chain overflowed the stack when dropped.
    #[test]
    fn moments_and_weights_keep_no_graph_of_earlier_updates() {
        let n = trained();
        for net in [&n.online, &n.target, &n.adam.m, &n.adam.v] {
            assert!(net.params().iter().all(|t| !t.track_op()));
        }
    }

    #[test]
    fn growth_keeps_old_outputs_and_zeroes_the_new_ones_everywhere() {
        let before = trained();
        let mut after = before.clone();
        after.grow(Stage::Three, 17);
        assert_eq!((after.stage(), after.actions()), (Stage::Three, 17));
        let x: Vec<f32> = (0..INPUTS).map(|i| (i % 5) as f32).collect();
        let rows = |net: &Mlp| {
            checked(
                net.forward(&checked(Tensor::from_slice(&x, (1, INPUTS), &Device::Cpu)))
                    .and_then(|q| q.flatten_all()?.to_vec1::<f32>()),
            )
        };
        for (old, new) in [
            (&before.online, &after.online),
            (&before.target, &after.target),
        ] {
            let (a, b) = (rows(old), rows(new));
            assert_eq!(&b[..10], &a[..], "old outputs keep their bits");
            assert!(b[10..].iter().all(|v| v.to_bits() == 0), "{b:?}");
        }
        // Every new parameter and moment is exactly zero; the old ones are unchanged.
        for (old, new) in [
            (&before.online, &after.online),
            (&before.adam.m, &after.adam.m),
            (&before.adam.v, &after.adam.v),
        ] {
            let (w0, w1) = (
                checked(old.params()[2].to_vec2::<f32>()),
                checked(new.params()[2].to_vec2::<f32>()),
            );
            for (r0, r1) in w0.iter().zip(&w1) {
                assert_eq!(&r1[..10], &r0[..]);
                assert!(r1[10..].iter().all(|v| v.to_bits() == 0));
            }
            let b1 = checked(new.params()[3].to_vec1::<f32>());
            assert!(b1[10..].iter().all(|v| v.to_bits() == 0));
        }
        // The old moments were not zero: growth kept what Adam had learnt.
        assert!(checked(before.adam.v.flat()).iter().any(|v| *v != 0.0));
        // And the grown network goes on learning in all 17 outputs.
        let mut rng = StdRng::seed_from_u64(3);
        let x: Vec<f32> = vec![0.5; INPUTS];
        after.learn(&x, 16, 1.0, None, &mut rng);
        assert!(after.recall(&x)[16] != 0.0);
    }

    #[test]
    fn the_target_network_is_copied_every_target_period_updates() {
        let n = trained(); // 10 transitions, batch 4: 7 updates, copies after 3 and 6
        assert_eq!(n.learning_steps(), 7);
        assert_ne!(checked(n.online.flat()), checked(n.target.flat()));
        let mut m = n.clone();
        let mut rng = StdRng::seed_from_u64(9);
        let x = vec![0.1; INPUTS];
        m.learn(&x, 0, 0.0, None, &mut rng);
        m.learn(&x, 0, 0.0, None, &mut rng);
        assert_eq!(m.learning_steps(), 9);
        assert_eq!(checked(m.online.flat()), checked(m.target.flat()));
    }
}
