//! The network memory's file, `.qnet`: everything needed to go on training exactly.
//!
//! Format version 1 (all integers and floats little-endian; `P` is the parameter
//! count of the layer sizes, `I` the inputs, 275):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `MARTAQN\0` |
//! | 4 | format version (u32) = 1 |
//! | 1 | stage the network was trained in (1–3) |
//! | 4 | number of layer sizes L (u32), inputs and outputs included |
//! | 4·L | layer sizes (u32): 275, the hidden sizes, the actions (10 or 17) |
//! | 4 | replay capacity (u32) |
//! | 4 | minibatch size (u32) |
//! | 4 | target period (u32) |
//! | 4 | learning rate (f32) |
//! | 4 | discount γ (f32) |
//! | 12 | Adam's β1, β2, ε (f32) |
//! | 8 | minibatch updates so far (u64): Adam's step and the target's clock |
//! | 4·P | online network: per layer the weights `[in, out]` row-major, then the biases |
//! | 4·P | target network, the same layout |
//! | 4·P | Adam's first moment, the same layout |
//! | 4·P | Adam's second moment, the same layout |
//! | 4 | transitions in the replay (u32) |
//! | 4 | the replay's ring position (u32): where the next transition goes |
//! | n × (9 + 8·I) | per transition in storage order: input (I f32), action index (u32), reward (f32), terminal (u8), next input (I f32, zeros after a terminal one) |
//! | 4 | seen states (u32) |
//! | m × 6 | per seen state in the order first seen: state (u16), tried-action bitmask (u32) |
//! | 4 | CRC-32 of every byte before it |

use super::adam::{Adam, BETA1, BETA2, EPSILON};
use super::dqn::{Hyperparameters, QNetwork};
use super::features::INPUTS;
use super::mlp::{Mlp, param_count};
use super::replay::{Replay, Stored};
use super::seen::SeenStates;
use crate::memory::{MemoryError, read_file, usable_in};
use marta_runtime::file::write_atomic;
use marta_vocab::Stage;
use std::path::Path;

/// The file's magic bytes.
pub const MAGIC: &[u8; 8] = b"MARTAQN\0";
/// The format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// Bytes from the magic to the layer count, inclusive.
const FIXED: usize = 8 + 4 + 1 + 4;
/// Bytes of the hyperparameters and the update count after the layer sizes.
const HYPER: usize = 4 * 8 + 8;
/// Bytes per stored transition.
const TRANSITION: usize = 9 + 8 * INPUTS;

impl QNetwork {
    /// The file bytes (see the module docs).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
        put_u32(&mut b, FORMAT_VERSION);
        b.push(self.stage.number());
        put_u32(&mut b, self.sizes().len() as u32);
        self.sizes().iter().for_each(|&s| put_u32(&mut b, s as u32));
        let h = &self.hyper;
        for v in [h.replay, h.batch, h.target_period as usize] {
            put_u32(&mut b, v as u32);
        }
        for v in [h.learning_rate, h.gamma, BETA1, BETA2, EPSILON] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&self.steps.to_le_bytes());
        for net in [&self.online, &self.target, &self.adam.m, &self.adam.v] {
            put_f32s(&mut b, &super::checked(net.flat()));
        }
        self.replay_bytes(&mut b);
        put_u32(&mut b, self.seen.len() as u32);
        for (s, mask) in self.seen.iter() {
            b.extend_from_slice(&s.to_le_bytes());
            put_u32(&mut b, mask);
        }
        let crc = crc32fast::hash(&b);
        put_u32(&mut b, crc);
        b
    }

    /// The replay's part of the file.
    fn replay_bytes(&self, b: &mut Vec<u8>) {
        let r = &self.replay;
        put_u32(b, r.len() as u32);
        put_u32(b, r.position() as u32);
        let zeros = [0.0f32; INPUTS];
        for t in (0..r.len()).map(|k| r.get(k)) {
            put_f32s(b, t.state);
            put_u32(b, t.action);
            b.extend_from_slice(&t.reward.to_le_bytes());
            b.push(u8::from(t.next.is_none()));
            put_f32s(b, t.next.unwrap_or(&zeros));
        }
    }

    /// Parses file bytes; `path` only labels the errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, MemoryError> {
        let layout = Layout::read(bytes, path)?;
        let body = &bytes[..layout.total - 4];
        if crc32fast::hash(body) != u32_at(bytes, layout.total - 4) {
            return Err(MemoryError::Corrupt {
                path: path.to_path_buf(),
            });
        }
        layout.parse(bytes, path)
    }

    /// Writes the network atomically: a temporary file beside `path`, synced, then
    /// renamed over it. A failed save leaves any existing file untouched.
    pub fn save(&self, path: &Path) -> Result<(), MemoryError> {
        Ok(write_atomic(path, &self.to_bytes())?)
    }

    /// Reads a network file as it is.
    pub fn load(path: &Path) -> Result<Self, MemoryError> {
        Self::from_bytes(&read_file(path)?, path)
    }

    /// Reads a network file for use in `stage`: a file from the same or an earlier
    /// stage is accepted, and its output layer grown from 10 to 17 actions when it
    /// enters stage 3.
    pub fn load_for_stage(path: &Path, stage: Stage) -> Result<Self, MemoryError> {
        let mut n = Self::load(path)?;
        usable_in(path, n.stage, stage)?;
        n.grow(stage, stage.actions());
        Ok(n)
    }
}

/// Where the parts of a file lie, read off its header and counts.
struct Layout {
    stage: Stage,
    sizes: Vec<usize>,
    /// Offset of the hyperparameters.
    hyper: usize,
    /// Offset of the replay's counts.
    replay: usize,
    /// Offset of the seen-state count.
    seen: usize,
    total: usize,
}

impl Layout {
    /// The layout, checking magic, version, stage and length.
    fn read(bytes: &[u8], path: &Path) -> Result<Self, MemoryError> {
        let p = || path.to_path_buf();
        let truncated = |expected| MemoryError::Truncated {
            path: p(),
            len: bytes.len(),
            expected,
        };
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(MemoryError::BadMagic { path: p() });
        }
        if bytes.len() < FIXED + 4 {
            return Err(truncated(FIXED + 4));
        }
        let version = u32_at(bytes, 8);
        if version != FORMAT_VERSION {
            return Err(MemoryError::WrongVersion {
                path: p(),
                found: version,
                oldest: FORMAT_VERSION,
                newest: FORMAT_VERSION,
            });
        }
        let layers = u32_at(bytes, 13) as usize;
        if !(3..=6).contains(&layers) {
            return Err(MemoryError::WrongStage {
                path: p(),
                reason: format!("{layers} layer sizes do not make a marta network"),
            });
        }
        let hyper = FIXED + 4 * layers;
        if bytes.len() < hyper + HYPER {
            return Err(truncated(hyper + HYPER + 4));
        }
        let sizes: Vec<usize> = (0..layers)
            .map(|k| u32_at(bytes, FIXED + 4 * k) as usize)
            .collect();
        let stage = check_shape(bytes[12], &sizes, path)?;
        let replay = hyper + HYPER + 16 * param_count(&sizes);
        if bytes.len() < replay + 8 {
            return Err(truncated(replay + 12));
        }
        let seen = replay + 8 + TRANSITION * u32_at(bytes, replay) as usize;
        if bytes.len() < seen + 4 {
            return Err(truncated(seen + 8));
        }
        let total = seen + 4 + 6 * u32_at(bytes, seen) as usize + 4;
        if bytes.len() != total {
            return Err(truncated(total));
        }
        Ok(Self {
            stage,
            sizes,
            hyper,
            replay,
            seen,
            total,
        })
    }

    /// The network the checked bytes hold.
    fn parse(self, bytes: &[u8], path: &Path) -> Result<QNetwork, MemoryError> {
        let invalid = |reason: String| MemoryError::Invalid {
            path: path.to_path_buf(),
            reason,
        };
        let h = self.hyper;
        let hyper = Hyperparameters {
            replay: u32_at(bytes, h) as usize,
            batch: u32_at(bytes, h + 4) as usize,
            target_period: u64::from(u32_at(bytes, h + 8)),
            learning_rate: f32_at(bytes, h + 12),
            gamma: f32_at(bytes, h + 16),
        };
        let adam = [
            f32_at(bytes, h + 20),
            f32_at(bytes, h + 24),
            f32_at(bytes, h + 28),
        ];
        if adam != [BETA1, BETA2, EPSILON] || hyper.batch == 0 || hyper.target_period == 0 {
            return Err(invalid(format!(
                "hyperparameters this build cannot train with: {hyper:?}, Adam {adam:?}"
            )));
        }
        let steps = u64_at(bytes, h + 32);
        let p = param_count(&self.sizes);
        let net = |k: usize| {
            let at = h + HYPER + 4 * p * k;
            Mlp::from_flat(&self.sizes, &f32s(&bytes[at..at + 4 * p]))
        };
        let tensor = |source| MemoryError::Tensor {
            path: path.to_path_buf(),
            source: Box::new(source),
        };
        let (online, target) = (net(0).map_err(tensor)?, net(1).map_err(tensor)?);
        let adam = Adam {
            m: net(2).map_err(tensor)?,
            v: net(3).map_err(tensor)?,
        };
        let replay = self.parse_replay(bytes, &hyper, path)?;
        let seen = self.parse_seen(bytes, path)?;
        Ok(QNetwork {
            stage: self.stage,
            hyper,
            online,
            target,
            adam,
            steps,
            replay,
            seen,
        })
    }

    /// The replay, checking its counts and action indices.
    fn parse_replay(
        &self,
        bytes: &[u8],
        hyper: &Hyperparameters,
        path: &Path,
    ) -> Result<Replay, MemoryError> {
        let (len, position) = (
            u32_at(bytes, self.replay) as usize,
            u32_at(bytes, self.replay + 4) as usize,
        );
        let actions = self.sizes[self.sizes.len() - 1];
        let fits = len <= hyper.replay
            && position < hyper.replay
            && (len == hyper.replay || position == len);
        if !fits {
            return Err(MemoryError::Corrupt {
                path: path.to_path_buf(),
            });
        }
        let mut stored = Vec::with_capacity(len);
        for k in 0..len {
            let at = self.replay + 8 + k * TRANSITION;
            let state = f32s(&bytes[at..at + 4 * INPUTS]);
            let action = u32_at(bytes, at + 4 * INPUTS);
            let reward = f32_at(bytes, at + 4 * INPUTS + 4);
            let terminal = bytes[at + 4 * INPUTS + 8];
            let next = f32s(&bytes[at + 4 * INPUTS + 9..at + TRANSITION]);
            if action as usize >= actions || terminal > 1 {
                return Err(MemoryError::Corrupt {
                    path: path.to_path_buf(),
                });
            }
            stored.push((state, action, reward, terminal == 1, next));
        }
        let transitions = stored.iter().map(|(s, a, r, terminal, n)| Stored {
            state: s,
            action: *a,
            reward: *r,
            next: (!terminal).then_some(&n[..]),
        });
        Ok(Replay::restore(hyper.replay, INPUTS, transitions, position))
    }

    /// The seen states; a state listed twice is corruption.
    fn parse_seen(&self, bytes: &[u8], path: &Path) -> Result<SeenStates, MemoryError> {
        let mut seen = SeenStates::default();
        for k in 0..u32_at(bytes, self.seen) as usize {
            let at = self.seen + 4 + 6 * k;
            let state = u16::from_le_bytes([bytes[at], bytes[at + 1]]);
            if !seen.insert(state, u32_at(bytes, at + 2)) {
                return Err(MemoryError::Corrupt {
                    path: path.to_path_buf(),
                });
            }
        }
        Ok(seen)
    }
}

/// The stage, if the layer sizes make a network of this build for it.
fn check_shape(stage: u8, sizes: &[usize], path: &Path) -> Result<Stage, MemoryError> {
    let actions = sizes.last().copied().unwrap_or(0);
    let hidden_ok = sizes.len() >= 3
        && sizes[1..sizes.len() - 1]
            .iter()
            .all(|&h| (1..=4096).contains(&h));
    match Stage::try_from(stage) {
        Ok(s) if hidden_ok && sizes[0] == INPUTS && actions == s.actions() => Ok(s),
        _ => Err(MemoryError::WrongStage {
            path: path.to_path_buf(),
            reason: format!("stage {stage} with layers {sizes:?} is not a marta network"),
        }),
    }
}

fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_f32s(b: &mut Vec<u8>, v: &[f32]) {
    v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_bits(u32_at(b, i))
}

fn u64_at(b: &[u8], i: usize) -> u64 {
    u64::from(u32_at(b, i)) | (u64::from(u32_at(b, i + 4)) << 32)
}

fn f32s(b: &[u8]) -> Vec<f32> {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::NetworkConfig;

    #[test]
    fn a_full_default_file_has_the_size_the_format_gives() {
        let mut n = QNetwork::new(Stage::Three, 17, &NetworkConfig::default(), 0.99, 1);
        let x = vec![0.25f32; INPUTS];
        for k in 0..10_500u32 {
            n.replay
                .push(&x, k % 17, 1.0, (k % 9 != 0).then_some(&x[..]));
        }
        for s in 0..300u16 {
            n.see(s * 7);
        }
        let p = param_count(n.sizes());
        assert_eq!(p, 275 * 64 + 64 + 64 * 17 + 17);
        let expected = FIXED + 4 * 3 + HYPER + 16 * p + 8 + 10_000 * TRANSITION + 4 + 6 * 300 + 4;
        let bytes = n.to_bytes();
        assert_eq!(bytes.len(), expected);
        assert_eq!(expected, 22_392_189);
        let back =
            QNetwork::from_bytes(&bytes, Path::new("full.qnet")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back.replay, n.replay);
        assert_eq!(back.seen, n.seen);
    }
}
