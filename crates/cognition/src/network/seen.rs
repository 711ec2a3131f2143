//! The states the network memory has seen, each with its tried actions: what the
//! table keeps beside its rows (the new-state reward, the `memory` curiosity scope).

const UNSEEN: u32 = u32::MAX;

/// Seen states in the order first seen, addressed directly over all 2^16 states.
#[derive(Debug, Clone, PartialEq)]
pub struct SeenStates {
    /// Position of each state in `states`, or `UNSEEN`.
    index: Vec<u32>,
    states: Vec<u16>,
    /// Per seen state: the bitmask of the actions tried in it since it was first seen.
    tried: Vec<u32>,
}

impl Default for SeenStates {
    fn default() -> Self {
        Self {
            index: vec![UNSEEN; 1 << 16],
            states: Vec::new(),
            tried: Vec::new(),
        }
    }
}

impl SeenStates {
    /// States seen.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// None seen yet.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// Whether `state` has been seen.
    pub fn contains(&self, state: u16) -> bool {
        self.index[state as usize] != UNSEEN
    }

    /// Records `state` as seen with `tried` actions; returns whether it was new (a
    /// state seen before keeps its mask).
    pub fn insert(&mut self, state: u16, tried: u32) -> bool {
        if self.contains(state) {
            return false;
        }
        self.index[state as usize] = self.states.len() as u32;
        self.states.push(state);
        self.tried.push(tried);
        true
    }

    /// The seen states with their masks, in the order first seen.
    pub fn iter(&self) -> impl Iterator<Item = (u16, u32)> + '_ {
        self.states.iter().copied().zip(self.tried.iter().copied())
    }

    /// The states, in the order first seen.
    pub fn states(&self) -> &[u16] {
        &self.states
    }

    /// The bitmask of the actions tried in `state`, if seen.
    pub fn tried(&self, state: u16) -> Option<u32> {
        let i = self.index[state as usize];
        (i != UNSEEN).then(|| self.tried[i as usize])
    }

    /// Records that action `index` was tried in `state` (an unseen state is left alone).
    pub fn mark_tried(&mut self, state: u16, index: usize) {
        let i = self.index[state as usize];
        if i != UNSEEN {
            self.tried[i as usize] |= 1 << index;
        }
    }
}
