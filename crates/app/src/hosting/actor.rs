//! The actors of a run over iceoryx2 (`marta actor sim|attention|cognition|recorder`),
//! each its own OS process or thread: the codelets built from the stage config, run
//! by the graph's nodes on either clock.

use crate::hosting::agent::{start_memory, world_seed};
use crate::hosting::record::RunRecorder;
use crate::hosting::registry::{self, Build};
use crate::store::Result;
use crate::store::config::StageConfig;
use crate::store::run::checkpoint_path;
use crate::store::write_atomic;
use marta_cognition::Mode;
use marta_cognition::codelet::CognitionCodelet;
use marta_runtime::Actor;
use marta_runtime::carry::FrameSlot;
use marta_runtime::ipc::{Delivery, Endpoint};
use marta_runtime::node::{self, Clock, Node, NodeStats};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Which clock an actor process runs on.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum ClockKind {
    /// Wait for every input.
    Lockstep,
    /// Tick at a period.
    Free,
}

/// One actor of a run, as `marta actor` and the launcher start it.
#[derive(Debug, Clone, clap::Args, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActorRequest {
    /// Which actor: a codelet's name in the graph (sim, attention, cognition, recorder).
    #[arg(value_parser = parse_actor)]
    #[serde(with = "actor_name")]
    pub kind: Actor,
    /// The run id that names the services.
    #[arg(long)]
    pub run: String,
    /// Stage configuration file.
    #[arg(long)]
    pub config: PathBuf,
    /// Cognition: start from this procedural memory.
    #[arg(long)]
    pub memory: Option<PathBuf>,
    /// Cognition: the folder of the checkpoints written at every episode end.
    #[arg(long)]
    pub checkpoints: Option<PathBuf>,
    /// Lockstep (wait for every input) or free-running (tick at a period).
    #[arg(long, value_enum, default_value = "lockstep")]
    pub clock: ClockKind,
    /// Free-running: the tick period, µs.
    #[arg(long, default_value_t = 200_000)]
    pub period_us: u64,
    /// Free-running: where to write the actor's tick and message counts.
    #[arg(long)]
    pub stats: Option<PathBuf>,
}

impl crate::hosting::child::Request for ActorRequest {
    const KIND: &'static str = "actor";

    fn label(&self) -> String {
        format!("actor-{}", self.kind.name())
    }
}

/// An actor that a process can run (every codelet; the launcher is not one).
pub fn parse_actor(s: &str) -> Result<Actor, crate::store::InputError> {
    Actor::from_name(s)
        .filter(|a| a.intake().is_some())
        .ok_or_else(|| {
            let names: Vec<&str> = Actor::codelets(true).iter().map(|a| a.name()).collect();
            crate::store::InputError(format!("`{s}`: use one of {}", names.join(", ")))
        })
}

/// An actor in a request file, by its name.
mod actor_name {
    use marta_runtime::Actor;

    pub fn serialize<S: serde::Serializer>(a: &Actor, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(a.name())
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Actor, D::Error> {
        let name = <String as serde::Deserialize>::deserialize(d)?;
        super::parse_actor(&name).map_err(serde::de::Error::custom)
    }
}

/// What an actor needs to know.
#[derive(Debug, Clone)]
pub struct ActorArgs {
    /// Run id (in every service name).
    pub run: String,
    /// The stage configuration.
    pub config: StageConfig,
    /// Cognition: start from this memory (a checkpoint or a previous stage's file).
    pub memory: Option<PathBuf>,
    /// Cognition: the folder of the checkpoints written at every episode end.
    pub checkpoints: Option<PathBuf>,
}

/// Runs one actor on `clock` until the launcher stops it; `stop` ends it from another
/// thread.
pub fn run(
    actor: Actor,
    args: &ActorArgs,
    clock: Clock,
    stop: Option<&AtomicBool>,
) -> Result<NodeStats> {
    let delivery = match clock {
        Clock::Lockstep => Delivery::Lossless,
        Clock::Free(_) => Delivery::LatestWins,
    };
    let ep = Endpoint::for_actor(&args.run, actor, delivery)?;
    let node = Node::new(&ep, clock, stop);
    let cfg = &args.config;
    let seeds = |e: u32| world_seed(cfg, e);
    let mut build = build(actor, args)?;
    let mut step = registry::step::<FrameSlot>(actor, &mut build)?;
    let stats = node::run(node, &mut *step, &seeds)?;
    tracing::info!(run = %args.run, actor = actor.name(), steps = stats.processed, "finished");
    Ok(stats)
}

/// What `actor` is built from: cognition's memory and the hook that writes a
/// checkpoint at every episode end; the recorder's sink (free-running, without a run
/// folder, it writes nothing).
fn build<'a>(actor: Actor, args: &'a ActorArgs) -> Result<Build<'a>> {
    let cfg = &args.config;
    let mut b = Build::new(cfg);
    match actor {
        Actor::Cognition => {
            b = b.with_memory(start_memory(cfg, args.memory.as_deref())?, Mode::Train);
            let dir = args.checkpoints.clone();
            b.on_end = Some(Box::new(move |c: &CognitionCodelet, log| match &dir {
                Some(d) => c
                    .cognition()
                    .memory()
                    .save(&checkpoint_path(d, log.header.episode))
                    .map_err(Into::into),
                None => Ok(()),
            }));
        }
        Actor::Recorder => {
            let sink = match &args.checkpoints {
                Some(run) => RunRecorder::new(cfg, run, args.memory.clone(), "actors")?,
                None => RunRecorder::new(
                    &cfg.without_recording_at_all(),
                    Path::new("."),
                    None,
                    "actors",
                )?,
            };
            b.sink = Some(Box::new(sink));
        }
        _ => {}
    }
    Ok(b)
}

/// Parses a run id: letters, digits, `-` and `_`, at most 40 characters.
pub fn check_run_id(run: &str) -> Result<()> {
    if run.is_empty()
        || run.len() > 40
        || !run
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(crate::store::InputError(format!(
            "--run `{run}`: use 1 to 40 letters, digits, `-` or `_`"
        ))
        .into());
    }
    Ok(())
}

/// Where a free-running actor writes its counts.
pub fn stats_file(dir: &Path, actor: Actor) -> PathBuf {
    dir.join(format!("free-{}.txt", actor.name()))
}

/// Writes an actor's counts to `file`.
pub fn write_stats(file: &Path, stats: &NodeStats) -> Result<()> {
    Ok(write_atomic(file, stats.to_line().as_bytes())?)
}
