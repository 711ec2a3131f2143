//! What every transport shares: the transport's name, what a training run produced,
//! the episode seeds, the memory a run starts from, and the in-process agent.

use crate::hosting::registry::{self, Build};
use crate::store::InputError;
use crate::store::Result;
use crate::store::config::StageConfig;
use marta_cognition::Memory;
use marta_cognition::Mode;
use marta_runtime::{Actor, EpisodeSummary, Ring};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How the codelets talk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// Direct calls in one thread, no IPC.
    Inproc,
    /// One thread per actor, over iceoryx2.
    Threads,
    /// One OS process per actor, over iceoryx2, supervised.
    Processes,
}

impl Transport {
    /// The name the command line and the config files use.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Inproc => "inproc",
            Transport::Threads => "threads",
            Transport::Processes => "processes",
        }
    }
}

impl std::str::FromStr for Transport {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        match s {
            "inproc" => Ok(Transport::Inproc),
            "threads" => Ok(Transport::Threads),
            "processes" => Ok(Transport::Processes),
            _ => Err(InputError(format!(
                "transport `{s}`: use processes, threads or inproc"
            ))),
        }
    }
}

/// The world's seed for `episode` of a run (the agent's is
/// [`marta_cognition::episode_seed`] of the run seed itself).
pub fn world_seed(cfg: &StageConfig, episode: u32) -> u64 {
    marta_cognition::episode_seed(cfg.training.seed ^ 0x5157, cfg.stage, episode)
}

/// The memory a run starts from: a file (a table or a network, told apart by its
/// magic), or an empty memory of the stage's learner, a network's weights drawn from
/// the run's seed.
pub fn start_memory(cfg: &StageConfig, from: Option<&Path>) -> Result<Memory> {
    Ok(match from {
        Some(p) => {
            Memory::load_for_stage(p, cfg.stage).map_err(crate::store::AppError::bad_input)?
        }
        None => empty_memory(cfg),
    })
}

/// An empty memory of the stage's learner (a network's weights from the run's seed).
pub fn empty_memory(cfg: &StageConfig) -> Memory {
    let seed = marta_cognition::episode_seed(cfg.training.seed, cfg.stage, 0);
    Memory::empty(&cfg.cognition, cfg.stage, seed)
}

/// The ring of a stage for direct calls (sim, attention, cognition; the recorder is
/// the caller's `on_step`), cognition with `memory` in `mode`.
pub fn inproc_agent(cfg: &StageConfig, memory: impl Into<Memory>, mode: Mode) -> Result<Ring> {
    let mut build = Build::new(cfg).with_memory(memory, mode);
    registry::ring(&Actor::codelets(false), &mut build)
}

/// Steps per second over the time spent in episodes.
pub fn rate(steps: u64, busy: Duration) -> f64 {
    steps as f64 / busy.as_secs_f64().max(1e-9)
}

/// What a training run produced.
#[derive(Debug)]
pub struct TrainOutcome {
    /// Every episode.
    pub episodes: Vec<EpisodeSummary>,
    /// The memory file written.
    pub memory: PathBuf,
    /// Agent steps per second, wall clock.
    pub steps_per_second: f64,
    /// Times the supervisor restarted the actors.
    pub restarts: u32,
}
