//! The learners of procedural memory behind one trait, and their registry.
//!
//! A learner is a [`Learner`] (what the agent asks of a procedural memory) with a
//! [`LearnerEntry`] (its name for `cognition.learner`, its file's magic, how to make
//! an empty one and how to read its file). Adding a learner is writing its module and
//! adding its entry to [`LEARNERS`]; the config, the memory files, the benches and
//! Python find it there.

use crate::config::CognitionConfig;
use crate::memory::{self, MemoryError};
use crate::procedural::Transition;
use crate::{CELLS, MAX_ACTIONS, network};
use marta_vocab::{Emphasis, Stage};
use rand::rngs::StdRng;
use serde::de::{self, DeserializeSeed, EnumAccess, VariantAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::any::Any;
use std::fmt;
use std::path::Path;
use std::sync::LazyLock;

/// Every learner; the first, the paper's Q-table, is the default.
pub static LEARNERS: &[&LearnerEntry] = &[&memory::TABLE, &network::NETWORK];

/// Parses a learner's file bytes; the path only labels the errors.
pub type Parse = fn(&[u8], &Path) -> Result<Box<dyn Learner>, MemoryError>;

/// One learner of the registry: its name, its file's magic, and how to make one.
#[derive(Debug)]
pub struct LearnerEntry {
    /// The name `cognition.learner` takes.
    pub name: &'static str,
    /// What it is, in one line.
    pub doc: &'static str,
    /// The first bytes of its memory file, which tell the learners' files apart.
    pub magic: &'static [u8; 8],
    /// An empty memory for a stage and config, its random parts drawn from a seed.
    pub empty: fn(&CognitionConfig, Stage, u64) -> Box<dyn Learner>,
    /// Parses its file's bytes.
    pub parse: Parse,
}

/// A procedural memory the agent learns with: Q-values per state, however it holds
/// them.
pub trait Learner: Any + fmt::Debug + Send + Sync {
    /// Its entry in [`LEARNERS`].
    fn entry(&self) -> &'static LearnerEntry;
    /// A copy of it, boxed.
    fn boxed_clone(&self) -> Box<dyn Learner>;
    /// The stage it was last trained in.
    fn stage(&self) -> Stage;
    /// Q-values per state: the actions.
    fn actions(&self) -> usize;
    /// States seen.
    fn len(&self) -> usize;
    /// No state seen yet.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Whether recall needs the step's network input ([`network::features`]).
    fn reads_input(&self) -> bool;
    /// Whether `state` has never been seen.
    fn is_new(&self, state: u32) -> bool;
    /// Records `state` as seen (a table draws its new row uniform in `[0, init_max)`
    /// from `rng`); returns whether it was new.
    fn create(&mut self, state: u32, init_max: f32, rng: &mut StdRng) -> bool;
    /// The Q-values of `state`, whose network input is `input`, padded with zeros;
    /// `None` for a state it holds no values for.
    fn recall(&self, state: u32, input: &[f32]) -> Option<[f32; MAX_ACTIONS]>;
    /// The Q-values for a salience map and emphasis (zeros for a state it holds no
    /// values for).
    fn q_values(&self, salience: &[f32; CELLS], emphasis: Option<Emphasis>) -> Vec<f32>;
    /// The bitmask of the actions tried in `state`, if seen.
    fn tried(&self, state: u32) -> Option<u32>;
    /// Records that action `index` was tried in `state` (an unseen state is left alone).
    fn mark_tried(&mut self, state: u32, index: usize);
    /// Learns from the transition `t` with the settings of `cfg`, drawing from `rng`.
    fn learn(&mut self, t: &Transition<'_>, cfg: &CognitionConfig, rng: &mut StdRng);
    /// Moves it to a later stage with `actions` actions: the new ones start at 0 and
    /// everything learnt is kept.
    fn grow(&mut self, stage: Stage, actions: usize);
    /// Its file's bytes, beginning with its entry's magic.
    fn to_bytes(&self) -> Vec<u8>;
}

/// A learner of the registry, as `cognition.learner` names it.
#[derive(Clone, Copy)]
pub struct LearnerKind(&'static LearnerEntry);

impl LearnerKind {
    /// The learner called `name`.
    pub fn named(name: &str) -> Option<Self> {
        LEARNERS.iter().find(|e| e.name == name).map(|e| Self(e))
    }

    /// The learner whose file `bytes` are, by their magic.
    pub fn of_file(bytes: &[u8]) -> Option<Self> {
        LEARNERS
            .iter()
            .find(|e| bytes.starts_with(e.magic))
            .map(|e| Self(e))
    }

    /// Every learner, the default first.
    pub fn all() -> impl Iterator<Item = Self> {
        LEARNERS.iter().map(|e| Self(e))
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        self.0.name
    }

    /// Its registry entry.
    pub fn entry(self) -> &'static LearnerEntry {
        self.0
    }

    /// Its place in [`LEARNERS`].
    fn index(self) -> usize {
        LEARNERS
            .iter()
            .position(|e| e.name == self.0.name)
            .unwrap_or(0)
    }
}

impl From<&'static LearnerEntry> for LearnerKind {
    fn from(e: &'static LearnerEntry) -> Self {
        Self(e)
    }
}

impl Default for LearnerKind {
    fn default() -> Self {
        Self(LEARNERS[0])
    }
}

impl PartialEq for LearnerKind {
    fn eq(&self, other: &Self) -> bool {
        self.0.name == other.0.name
    }
}

impl Eq for LearnerKind {}

impl fmt::Debug for LearnerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0.name)
    }
}

/// The learners' names, in registry order, for serde's messages.
static NAMES: LazyLock<Vec<&'static str>> =
    LazyLock::new(|| LEARNERS.iter().map(|e| e.name).collect());

// A learner is read and written as a unit enum variant, as a derived enum of the
// registry's names would be, so configs and their error messages stay as they were.
impl Serialize for LearnerKind {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_unit_variant("LearnerKind", self.index() as u32, self.name())
    }
}

impl<'de> Deserialize<'de> for LearnerKind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_enum("LearnerKind", &NAMES, KindVisitor)
    }
}

/// Reads the enum: a variant naming a learner, with no data.
struct KindVisitor;

impl<'de> Visitor<'de> for KindVisitor {
    type Value = LearnerKind;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("enum LearnerKind")
    }

    fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<LearnerKind, A::Error> {
        let (kind, variant) = data.variant_seed(NameSeed)?;
        variant.unit_variant()?;
        Ok(kind)
    }
}

/// Reads a variant's name.
struct NameSeed;

impl<'de> DeserializeSeed<'de> for NameSeed {
    type Value = LearnerKind;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<LearnerKind, D::Error> {
        d.deserialize_identifier(self)
    }
}

impl Visitor<'_> for NameSeed {
    type Value = LearnerKind;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("variant identifier")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<LearnerKind, E> {
        LearnerKind::named(v).ok_or_else(|| E::unknown_variant(v, &NAMES))
    }
}
