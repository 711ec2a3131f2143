//! Procedural memory M_P: one Q-row per state seen, saved in a versioned binary file.
//!
//! File format, version 3 (all integers little-endian); version 2, for the memories
//! whose states are 16 bits (stages 1–3), has each state as a u16:
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `MARTAPM\0` |
//! | 4 | format version (u32) = 2 |
//! | 1 | stage the memory was trained in (1–4) |
//! | 4 | actions per row (u32): 10, 17 or 19 |
//! | 4 | number of rows (u32) |
//! | rows × (8 + 4·actions) | state (u32; u16 in version 2), the Q-values (f32) in action order, then the bitmask (u32) of the actions tried in the state since its row was made |
//! | 4 | CRC-32 of every byte before it |
//!
//! Version 1 files (no bitmask) still load, with nothing tried. Rows are stored in
//! the order they were created, so a save → load round trip gives the same bits and
//! the same iteration order.

use crate::config::CognitionConfig;
use crate::learner::{Learner, LearnerEntry};
use crate::procedural::Transition;
use crate::{CELLS, MAX_ACTIONS, learning};
use marta_runtime::file::write_atomic;
use marta_vocab::{Emphasis, Stage};
use rand::RngExt;
use rand::rngs::StdRng;
use std::path::{Path, PathBuf};

/// The file's magic bytes.
pub const MAGIC: &[u8; 8] = b"MARTAPM\0";
/// The newest format version this build writes (for memories with trace states).
pub const FORMAT_VERSION: u32 = 3;
/// The version written for memories whose states all fit 16 bits (stages 1–3), so
/// that their files keep their bytes.
pub const SHORT_STATES_VERSION: u32 = 2;
/// The oldest format version this build reads.
pub const OLDEST_VERSION: u32 = 1;
const NO_ROW: u32 = u32::MAX;
/// The state's bits read off the salience map; the trace's sit above them.
const VIEW_BITS: u32 = 0xFFFF;
/// The largest state any stage makes (the view and two trace bits).
const MAX_STATE: u32 = (1 << 18) - 1;
/// The table in the registry of learners.
pub static TABLE: LearnerEntry = LearnerEntry {
    name: "table",
    doc: "one Q-row per state seen, learnt by one-step Q-learning (the paper)",
    magic: MAGIC,
    empty: |_, stage, _| Box::new(ProceduralMemory::new(stage, stage.actions())),
    parse: |bytes, path| Ok(Box::new(ProceduralMemory::from_bytes(bytes, path)?)),
};
const HEADER: usize = 8 + 4 + 1 + 4 + 4;

/// Why a memory file could not be saved or loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MemoryError {
    /// Reading failed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        error: std::io::Error,
    },
    /// The file could not be written whole.
    #[error(transparent)]
    Write(#[from] marta_runtime::file::AtomicWriteError),
    /// Not a procedural-memory file.
    #[error("{}: not a marta procedural-memory file (bad magic bytes)", path.display())]
    BadMagic {
        /// The file.
        path: PathBuf,
    },
    /// Written by another format version.
    #[error("{}: format version {found}, but this build reads versions {oldest} to {newest}", path.display())]
    WrongVersion {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The oldest version this build reads.
        oldest: u32,
        /// The newest version this build reads.
        newest: u32,
    },
    /// The file ends early.
    #[error("{}: truncated ({len} bytes, expected {expected})", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Its length.
        len: usize,
        /// The length its header implies.
        expected: usize,
    },
    /// The checksum does not match.
    #[error("{}: corrupt (checksum mismatch)", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
    },
    /// The file's stage or action count cannot be used in the requested stage.
    #[error("{}: {reason}", path.display())]
    WrongStage {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The file is well formed but holds settings this build cannot use.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The file's numbers could not be made into tensors.
    #[error("{}: cannot build the network", path.display())]
    Tensor {
        /// The file.
        path: PathBuf,
        /// Candle's error (boxed: it is large, and this is rare).
        source: Box<candle_core::Error>,
    },
}

/// Q-rows addressed by state. Lookup is a direct index over the states, 2^16 of them
/// until a state with trace bits (stage 4) widens it.
#[derive(Debug, Clone, PartialEq)]
pub struct ProceduralMemory {
    stage: Stage,
    actions: usize,
    /// Row index of each state, or `NO_ROW`.
    index: Vec<u32>,
    /// States in creation order.
    states: Vec<u32>,
    /// Q-values, `actions` per row.
    values: Vec<f32>,
    /// Per row: the bitmask of the actions tried in its state since it was made.
    tried: Vec<u32>,
}

impl ProceduralMemory {
    /// An empty memory for `stage` with `actions` values per row.
    pub fn new(stage: Stage, actions: usize) -> Self {
        Self {
            stage,
            actions,
            index: vec![NO_ROW; 1 << 16],
            states: Vec::new(),
            values: Vec::new(),
            tried: Vec::new(),
        }
    }

    /// The stage it was last trained in.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Values per row.
    pub fn actions(&self) -> usize {
        self.actions
    }

    /// Number of rows (states seen).
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// No row yet.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// The states, in creation order.
    pub fn states(&self) -> &[u32] {
        &self.states
    }

    /// The row of a state, if seen.
    pub fn row(&self, state: u32) -> Option<&[f32]> {
        let i = self.position(state);
        (i != NO_ROW)
            .then(|| &self.values[i as usize * self.actions..(i as usize + 1) * self.actions])
    }

    /// The row of a state, mutable, if seen.
    pub fn row_mut(&mut self, state: u32) -> Option<&mut [f32]> {
        let i = self.position(state);
        let n = self.actions;
        (i != NO_ROW).then(move || &mut self.values[i as usize * n..(i as usize + 1) * n])
    }

    /// The bitmask of the actions tried in `state` since its row was made, if seen.
    pub fn tried(&self, state: u32) -> Option<u32> {
        let i = self.position(state);
        (i != NO_ROW).then(|| self.tried[i as usize])
    }

    /// Records that action `index` was tried in `state` (a state without a row is
    /// left alone).
    pub fn mark_tried(&mut self, state: u32, index: usize) {
        let i = self.position(state);
        if i != NO_ROW {
            self.tried[i as usize] |= 1 << index;
        }
    }

    /// The row index of `state`, or `NO_ROW`.
    fn position(&self, state: u32) -> u32 {
        self.index.get(state as usize).copied().unwrap_or(NO_ROW)
    }

    /// Recall: the row of `state`, creating it if the state is new: a state with
    /// trace bits starts as a copy of the row of the same view without them, if there
    /// is one; any other as [`fresh_values`]. Returns whether a row was created.
    pub fn recall_or_create(&mut self, state: u32, init_max: f32, rng: &mut StdRng) -> bool {
        if self.position(state) != NO_ROW {
            return false;
        }
        // A trace state's view row, if any (a view state is its own view, and new).
        let view = self.position(state & VIEW_BITS);
        if self.index.len() <= state as usize {
            self.index.resize(state as usize + 1, NO_ROW);
        }
        self.index[state as usize] = self.states.len() as u32;
        self.states.push(state);
        if view == NO_ROW {
            self.values
                .extend(fresh_values(self.actions, init_max, rng));
        } else {
            let at = view as usize * self.actions;
            self.values.extend_from_within(at..at + self.actions);
        }
        self.tried.push(0);
        true
    }

    /// Moves the memory to a later stage, growing every row to `actions` values; the
    /// new actions start at 0 and the old values are kept.
    pub fn grow(&mut self, stage: Stage, actions: usize) {
        self.stage = stage;
        if actions <= self.actions {
            return;
        }
        let old = self.actions;
        let mut values = Vec::with_capacity(self.states.len() * actions);
        for row in self.values.chunks_exact(old) {
            values.extend_from_slice(row);
            values.extend(std::iter::repeat_n(0.0, actions - old));
        }
        self.values = values;
        self.actions = actions;
    }

    /// The file bytes (see the module docs).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(HEADER + self.states.len() * (6 + 4 * self.actions) + 4);
        let short = self.states.iter().all(|&s| s <= VIEW_BITS) && !self.stage.has_trace();
        let version = if short {
            SHORT_STATES_VERSION
        } else {
            FORMAT_VERSION
        };
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&version.to_le_bytes());
        b.push(self.stage.number());
        b.extend_from_slice(&(self.actions as u32).to_le_bytes());
        b.extend_from_slice(&(self.states.len() as u32).to_le_bytes());
        for (k, &s) in self.states.iter().enumerate() {
            if short {
                b.extend_from_slice(&(s as u16).to_le_bytes());
            } else {
                b.extend_from_slice(&s.to_le_bytes());
            }
            for v in &self.values[k * self.actions..(k + 1) * self.actions] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b.extend_from_slice(&self.tried[k].to_le_bytes());
        }
        let crc = crc32fast::hash(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }

    /// Parses file bytes; `path` only labels the errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, MemoryError> {
        let p = || path.to_path_buf();
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(MemoryError::BadMagic { path: p() });
        }
        if bytes.len() < HEADER + 4 {
            return Err(MemoryError::Truncated {
                path: p(),
                len: bytes.len(),
                expected: HEADER + 4,
            });
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let version = u32_at(8);
        if !(OLDEST_VERSION..=FORMAT_VERSION).contains(&version) {
            return Err(MemoryError::WrongVersion {
                path: p(),
                found: version,
                oldest: OLDEST_VERSION,
                newest: FORMAT_VERSION,
            });
        }
        let stage_byte = bytes[12];
        let actions = u32_at(13) as usize;
        let rows = u32_at(17) as usize;
        let stage = match Stage::try_from(stage_byte) {
            Ok(s) if [10, 17, 19].contains(&actions) => s,
            _ => {
                return Err(MemoryError::WrongStage {
                    path: p(),
                    reason: format!(
                        "stage {stage_byte} with {actions} actions per row is not a marta stage"
                    ),
                });
            }
        };
        let mask_bytes = if version >= 2 { 4 } else { 0 };
        let state_bytes = if version >= 3 { 4 } else { 2 };
        let expected = HEADER + rows * (state_bytes + 4 * actions + mask_bytes) + 4;
        if bytes.len() != expected {
            return Err(MemoryError::Truncated {
                path: p(),
                len: bytes.len(),
                expected,
            });
        }
        let body = &bytes[..expected - 4];
        if crc32fast::hash(body) != u32_at(expected - 4) {
            return Err(MemoryError::Corrupt { path: p() });
        }
        let mut m = Self::new(stage, actions);
        let mut i = HEADER;
        for k in 0..rows {
            let s = if state_bytes == 4 {
                u32_at(i)
            } else {
                u32::from(u16::from_le_bytes([bytes[i], bytes[i + 1]]))
            };
            i += state_bytes;
            if s > MAX_STATE || m.position(s) != NO_ROW {
                return Err(MemoryError::Corrupt { path: p() });
            }
            if m.index.len() <= s as usize {
                m.index.resize(s as usize + 1, NO_ROW);
            }
            m.index[s as usize] = k as u32;
            m.states.push(s);
            for _ in 0..actions {
                m.values.push(f32::from_le_bytes([
                    bytes[i],
                    bytes[i + 1],
                    bytes[i + 2],
                    bytes[i + 3],
                ]));
                i += 4;
            }
            m.tried.push(if mask_bytes > 0 {
                i += 4;
                u32_at(i - 4)
            } else {
                0
            });
        }
        Ok(m)
    }

    /// Writes the memory atomically: a temporary file beside `path`, synced, then
    /// renamed over it. A failed save leaves any existing file untouched.
    pub fn save(&self, path: &Path) -> Result<(), MemoryError> {
        Ok(write_atomic(path, &self.to_bytes())?)
    }

    /// Reads a memory file as it is.
    pub fn load(path: &Path) -> Result<Self, MemoryError> {
        Self::from_bytes(&read_file(path)?, path)
    }

    /// Reads a memory file for use in `stage`: a file from the same or an earlier stage
    /// is accepted, and grown to the stage's actions (10 to 17 entering stage 3, to 19
    /// entering stage 4).
    pub fn load_for_stage(path: &Path, stage: Stage) -> Result<Self, MemoryError> {
        let mut m = Self::load(path)?;
        usable_in(path, m.stage, stage)?;
        m.grow(stage, stage.actions());
        Ok(m)
    }
}

impl Learner for ProceduralMemory {
    fn entry(&self) -> &'static LearnerEntry {
        &TABLE
    }

    fn boxed_clone(&self) -> Box<dyn Learner> {
        Box::new(self.clone())
    }

    fn stage(&self) -> Stage {
        self.stage
    }

    fn actions(&self) -> usize {
        self.actions
    }

    fn len(&self) -> usize {
        self.states.len()
    }

    fn reads_input(&self) -> bool {
        false
    }

    fn is_new(&self, state: u32) -> bool {
        self.position(state) == NO_ROW
    }

    fn create(&mut self, state: u32, init_max: f32, rng: &mut StdRng) -> bool {
        self.recall_or_create(state, init_max, rng)
    }

    fn recall(&self, state: u32, _input: &[f32]) -> Option<[f32; MAX_ACTIONS]> {
        let mut row = [0.0f32; MAX_ACTIONS];
        row[..self.actions].copy_from_slice(self.row(state)?);
        Some(row)
    }

    fn q_values(&self, salience: &[f32; CELLS], _emphasis: Option<Emphasis>) -> Vec<f32> {
        self.row(u32::from(crate::state::encode(salience)))
            .map_or_else(|| vec![0.0; self.actions], <[f32]>::to_vec)
    }

    fn tried(&self, state: u32) -> Option<u32> {
        ProceduralMemory::tried(self, state)
    }

    fn mark_tried(&mut self, state: u32, index: usize) {
        ProceduralMemory::mark_tried(self, state, index);
    }

    /// The one-step Q update of the transition's row, with α and γ of `cfg`.
    fn learn(&mut self, t: &Transition<'_>, cfg: &CognitionConfig, _rng: &mut StdRng) {
        // The next row as it was before this update (it may be the same row).
        let next = t.next.map(|(s, _)| {
            let mut row = [0.0f32; MAX_ACTIONS];
            if let Some(r) = self.row(s) {
                row[..r.len()].copy_from_slice(r);
            }
            row
        });
        let n = self.actions;
        if let Some(q) = self.row_mut(t.state) {
            let next = next.as_ref().map(|r| &r[..n]);
            learning::q_update(&mut q[t.action], t.reward, next, cfg.alpha, cfg.gamma);
        }
    }

    fn grow(&mut self, stage: Stage, actions: usize) {
        ProceduralMemory::grow(self, stage, actions);
    }

    fn to_bytes(&self) -> Vec<u8> {
        ProceduralMemory::to_bytes(self)
    }
}

/// A memory file's bytes.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, MemoryError> {
    std::fs::read(path).map_err(|error| MemoryError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// A memory trained in `trained` serves the same stage or a later one, never an
/// earlier one.
pub(crate) fn usable_in(path: &Path, trained: Stage, stage: Stage) -> Result<(), MemoryError> {
    if trained > stage {
        return Err(MemoryError::WrongStage {
            path: path.to_path_buf(),
            reason: format!(
                "trained in stage {trained}, cannot be used in the earlier stage {stage}"
            ),
        });
    }
    Ok(())
}

/// The values of a fresh Q-row of `actions` values, uniform in `[0, init_max)` from
/// `rng`: how a new row is made in training, and how test mode acts on a state it has
/// never seen (without storing it).
pub fn fresh_values(
    actions: usize,
    init_max: f32,
    rng: &mut StdRng,
) -> impl Iterator<Item = f32> + '_ {
    (0..actions).map(move |_| {
        if init_max > 0.0 {
            rng.random_range(0.0..init_max)
        } else {
            0.0
        }
    })
}
