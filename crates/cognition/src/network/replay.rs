//! Experience replay: a ring of the last transitions, sampled uniformly.

use rand::RngExt;
use rand::rngs::StdRng;

/// Transitions in a ring of fixed capacity; once full, a new one replaces the oldest.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    capacity: usize,
    inputs: usize,
    /// Where the next transition goes.
    next: usize,
    /// Inputs of the states, `inputs` per transition.
    states: Vec<f32>,
    actions: Vec<u32>,
    rewards: Vec<f32>,
    /// Whether the transition ended in a failure (no bootstrap).
    terminal: Vec<bool>,
    /// Inputs of the next states (zeros after a terminal one).
    next_states: Vec<f32>,
}

/// A minibatch, flattened for the tensors.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// Inputs, `[n, inputs]` row-major.
    pub states: Vec<f32>,
    /// Action index of each transition.
    pub actions: Vec<u32>,
    /// Reward of each transition.
    pub rewards: Vec<f32>,
    /// 0 after a terminal transition, else 1: the bootstrap's weight.
    pub go_on: Vec<f32>,
    /// Next inputs, `[n, inputs]` row-major.
    pub next_states: Vec<f32>,
}

/// One stored transition, borrowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stored<'a> {
    /// The state's input.
    pub state: &'a [f32],
    /// The action index.
    pub action: u32,
    /// The reward.
    pub reward: f32,
    /// The next state's input, or `None` after a terminal transition.
    pub next: Option<&'a [f32]>,
}

impl Replay {
    /// An empty ring of `capacity` transitions of `inputs` values each.
    pub fn new(capacity: usize, inputs: usize) -> Self {
        Self {
            capacity,
            inputs,
            next: 0,
            states: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            terminal: Vec::new(),
            next_states: Vec::new(),
        }
    }

    /// Capacity in transitions.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Nothing held yet.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// The ring position: where the next transition goes.
    pub fn position(&self) -> usize {
        self.next
    }

    /// Stores a transition; `next` is `None` when it ended in a failure.
    pub fn push(&mut self, state: &[f32], action: u32, reward: f32, next: Option<&[f32]>) {
        let zeros = vec![0.0; self.inputs];
        let next_input = next.unwrap_or(&zeros);
        if self.len() < self.capacity {
            self.states.extend_from_slice(state);
            self.actions.push(action);
            self.rewards.push(reward);
            self.terminal.push(next.is_none());
            self.next_states.extend_from_slice(next_input);
        } else {
            let (k, n) = (self.next, self.inputs);
            self.states[k * n..(k + 1) * n].copy_from_slice(state);
            self.actions[k] = action;
            self.rewards[k] = reward;
            self.terminal[k] = next.is_none();
            self.next_states[k * n..(k + 1) * n].copy_from_slice(next_input);
        }
        self.next = (self.next + 1) % self.capacity;
    }

    /// Transition `k` in storage order.
    pub fn get(&self, k: usize) -> Stored<'_> {
        let n = self.inputs;
        Stored {
            state: &self.states[k * n..(k + 1) * n],
            action: self.actions[k],
            reward: self.rewards[k],
            next: (!self.terminal[k]).then(|| &self.next_states[k * n..(k + 1) * n]),
        }
    }

    /// Restores a ring from its transitions in storage order and its position.
    pub fn restore<'a>(
        capacity: usize,
        inputs: usize,
        transitions: impl Iterator<Item = Stored<'a>>,
        position: usize,
    ) -> Self {
        let mut r = Self::new(capacity, inputs);
        for t in transitions {
            r.push(t.state, t.action, t.reward, t.next);
        }
        r.next = position;
        r
    }

    /// `n` transitions drawn uniformly with replacement from `rng`.
    pub fn sample(&self, n: usize, rng: &mut StdRng) -> Batch {
        let mut b = Batch {
            states: Vec::with_capacity(n * self.inputs),
            actions: Vec::with_capacity(n),
            rewards: Vec::with_capacity(n),
            go_on: Vec::with_capacity(n),
            next_states: Vec::with_capacity(n * self.inputs),
        };
        for _ in 0..n {
            let k = rng.random_range(0..self.len());
            let t = self.get(k);
            b.states.extend_from_slice(t.state);
            b.actions.push(t.action);
            b.rewards.push(t.reward);
            b.go_on.push(if t.next.is_some() { 1.0 } else { 0.0 });
            b.next_states
                .extend_from_slice(&self.next_states[k * self.inputs..(k + 1) * self.inputs]);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_ring_replaces_the_oldest_and_keeps_its_position() {
        let mut r = Replay::new(3, 1);
        for k in 0..5 {
            r.push(&[k as f32], k, k as f32, (k != 3).then_some(&[0.5][..]));
        }
        assert_eq!(r.len(), 3);
        assert_eq!(r.position(), 2);
        // Slots: 0 ← transition 3, 1 ← 4, 2 ← 2.
        assert_eq!(r.get(0).state, &[3.0]);
        assert_eq!(r.get(0).next, None);
        assert_eq!(r.get(1).action, 4);
        assert_eq!(r.get(2).reward, 2.0);
        let copy = Replay::restore(3, 1, (0..3).map(|k| r.get(k)), r.position());
        assert_eq!(copy, r);
        let b = r.sample(8, &mut StdRng::seed_from_u64(1));
        assert_eq!((b.states.len(), b.go_on.len()), (8, 8));
        assert!(b.states.iter().all(|s| [2.0, 3.0, 4.0].contains(s)));
    }
}
