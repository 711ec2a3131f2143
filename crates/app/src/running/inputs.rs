//! Every loader of bytes that come from outside, one entry per kind of input, for the
//! fuzzers (`fuzz/`) and the corpus tests: whatever the bytes, a loader returns an
//! error naming what is wrong, and never panics.

use crate::store::config::{ConfigKind, StageConfig};
use marta_cognition::Memory;
use marta_runtime::EpisodeSummary;
use marta_runtime::messages::{
    self, AttentionControl, Body, Command, Frame, Message, Salience, StepLog,
};
use std::path::Path;

/// A kind of outside input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// A config file (TOML): stage, curriculum, validation scenario or study.
    Config,
    /// A procedural memory (`.qmem`).
    Memory,
    /// A message's bytes: the first byte picks the type, the rest is the message.
    Message,
    /// A recording (MCAP), as `marta replay` reads it.
    Mcap,
    /// A `metrics.csv`.
    Metrics,
}

impl Input {
    /// Every kind.
    pub const ALL: [Input; 5] = [
        Input::Config,
        Input::Memory,
        Input::Message,
        Input::Mcap,
        Input::Metrics,
    ];

    /// Its name: the fuzz target's and the corpus folder's (`fuzz/corpus/<name>`).
    pub fn name(self) -> &'static str {
        match self {
            Input::Config => "config",
            Input::Memory => "memory",
            Input::Message => "message",
            Input::Mcap => "mcap",
            Input::Metrics => "metrics",
        }
    }

    /// Feeds `bytes` to the loader; returns whether they were accepted.
    pub fn feed(self, bytes: &[u8]) -> bool {
        let label = Path::new("fuzz-input");
        match self {
            Input::Config => config(bytes, label),
            Input::Memory => Memory::from_bytes(bytes, label).is_ok(),
            Input::Message => message(bytes),
            Input::Mcap => mcap(bytes, label),
            Input::Metrics => crate::store::metrics::parse(bytes, label).is_ok(),
        }
    }
}

/// A config file, checked by the loader of its kind (as `config check` does).
fn config(bytes: &[u8], label: &Path) -> bool {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return false;
    };
    let Ok(table) = toml::from_str::<toml::Table>(text) else {
        return false;
    };
    match ConfigKind::of(&table) {
        ConfigKind::Stage => StageConfig::from_toml(text, label).is_ok(),
        ConfigKind::Curriculum => {
            toml::from_str::<crate::running::curriculum::CurriculumConfig>(text).is_ok()
        }
        ConfigKind::Scenario => toml::from_str::<crate::running::validate::Scenario>(text).is_ok(),
        ConfigKind::Study => crate::running::study::parse(text, label).is_ok(),
    }
}

/// Decodes a message of the type the first byte picks, zero-padded to its size, and
/// runs what its receiver checks.
fn message(bytes: &[u8]) -> bool {
    let Some((&kind, rest)) = bytes.split_first() else {
        return false;
    };
    fn padded<T: Message>(rest: &[u8]) -> Result<Box<T>, messages::MessageError> {
        let mut b = rest.to_vec();
        b.resize(std::mem::size_of::<T>(), 0);
        messages::decode::<T>(&b)
    }
    match kind % 6 {
        0 => padded::<Frame>(rest).and_then(|f| f.check_all()).is_ok(),
        1 => padded::<Salience>(rest).and_then(|s| s.check_all()).is_ok(),
        2 => padded::<Command>(rest)
            .and_then(|c| c.kind().map(|_| ()))
            .is_ok(),
        3 => padded::<StepLog>(rest)
            .and_then(|l| EpisodeSummary::new(l.header.episode).add(&l).map(|_| ()))
            .is_ok(),
        4 => padded::<Body>(rest).is_ok(),
        _ => padded::<AttentionControl>(rest).is_ok(),
    }
}

/// A recording, read the way `marta replay` reads it: summary, steps, config.
fn mcap(bytes: &[u8], label: &Path) -> bool {
    let Ok(rec) = marta_record::Recording::from_bytes(bytes.to_vec(), label) else {
        return false;
    };
    let summary = crate::running::replay::summary(&rec).is_ok();
    let steps = rec.steps().is_ok();
    let config = crate::running::replay::config(&rec).is_ok();
    summary && steps && config
}
