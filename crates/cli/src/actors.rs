//! The actors of a run over iceoryx2 (`marta actor sim|attention|cognition|recorder`),
//! each its own OS process (or thread), in lockstep: every step waits for its input.
//!
//! Protocol, per episode: the launcher sends `Command{RESET}`; sim answers with
//! `Frame` step 0; attention answers every `Frame` k with `Salience` k, using the
//! `AttentionControl` of step k − 1 (none at step 0); cognition answers every
//! `Salience` with `AttentionControl` then `Command` (unless the episode ended) and
//! always a `StepLog`. At an episode's end cognition first writes its checkpoint, then
//! sends the last `StepLog`, which tells the launcher to start the next episode.

use crate::config::StageConfig;
use anyhow::{Context, Result, bail};
use marta_attention::codelet::AttentionCodelet;
use marta_cognition::codelet::CognitionCodelet;
use marta_cognition::memory::ProceduralMemory;
use marta_cognition::{Cognition, Mode, actions};
use marta_runtime::Codelet;
use marta_runtime::ipc::{Delivery, Endpoint, IpcError};
use marta_runtime::messages::{
    AttentionControl, Command, Frame, Hello, Message, Salience, StepLog, command_kind,
};
use marta_sim::codelet::SimCodelet;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Which actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ActorKind {
    /// World and renderer.
    Sim,
    /// The attentional system.
    Attention,
    /// The cognitive system.
    Cognition,
    /// Counts every message (MCAP recording is a later issue).
    Recorder,
}

impl ActorKind {
    /// All four, in `Hello::actor` order.
    pub const ALL: [ActorKind; 4] = [
        ActorKind::Sim,
        ActorKind::Attention,
        ActorKind::Cognition,
        ActorKind::Recorder,
    ];

    /// The name on the command line and in node names.
    pub fn name(self) -> &'static str {
        match self {
            ActorKind::Sim => "sim",
            ActorKind::Attention => "attention",
            ActorKind::Cognition => "cognition",
            ActorKind::Recorder => "recorder",
        }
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
    /// Cognition: the checkpoint written at every episode end.
    pub checkpoint: Option<PathBuf>,
}

/// How long an idle actor waits for its next input before it gives up.
const IDLE: Duration = Duration::from_secs(3600);

/// Announces the actor; keep the returned publisher alive while the actor runs.
pub(crate) fn hello(
    endpoint: &Endpoint,
    kind: ActorKind,
) -> Result<marta_runtime::ipc::Outbox<Hello>> {
    let out = endpoint.outbox::<Hello>()?;
    let mut h = Hello::zeroed_message();
    h.actor = ActorKind::ALL.iter().position(|k| *k == kind).unwrap_or(0) as u32;
    h.pid = std::process::id();
    h.stamp(0, 0);
    out.send_copy(&h)?;
    Ok(out)
}

/// Zeroed small messages by value.
trait Zeroed: Message {
    fn zeroed_message() -> Self {
        bytemuck::Zeroable::zeroed()
    }
}
impl<T: Message> Zeroed for T {}

/// Runs one actor until the launcher stops it. `stop` ends it from another thread.
pub fn run(kind: ActorKind, args: &ActorArgs, stop: Option<&AtomicBool>) -> Result<()> {
    let endpoint = Endpoint::new(&args.run, kind.name(), Delivery::Lossless)?;
    let outcome = match kind {
        ActorKind::Sim => sim(&endpoint, args, stop),
        ActorKind::Attention => attention(&endpoint, args, stop),
        ActorKind::Cognition => cognition(&endpoint, args, stop),
        ActorKind::Recorder => recorder(&endpoint, args, stop),
    };
    match outcome {
        Err(e) if matches!(e.downcast_ref::<IpcError>(), Some(IpcError::Interrupted)) => Ok(()),
        other => other,
    }
}

fn sim(ep: &Endpoint, args: &ActorArgs, stop: Option<&AtomicBool>) -> Result<()> {
    let mut codelet = SimCodelet::new(&args.config.sim())?;
    let commands = ep.inbox::<Command>()?;
    let frames = ep.outbox::<Frame>()?;
    let _hello = hello(ep, ActorKind::Sim)?;
    loop {
        let cmd = commands.receive_timeout(ep, IDLE, stop)?;
        if cmd.kind == command_kind::SHUTDOWN {
            return Ok(());
        }
        frames.send_with(|f| codelet.process(&cmd, f))??;
    }
}

fn attention(ep: &Endpoint, args: &ActorArgs, stop: Option<&AtomicBool>) -> Result<()> {
    let mut codelet = AttentionCodelet::new(&args.config.attention)?;
    let frames = ep.inbox::<Frame>()?;
    let controls = ep.inbox::<AttentionControl>()?;
    let salience = ep.outbox::<Salience>()?;
    let _hello = hello(ep, ActorKind::Attention)?;
    loop {
        let frame = frames.receive_timeout(ep, IDLE, stop)?;
        frame.check()?;
        let (episode, step) = (frame.header.episode, frame.header.step);
        let control = if step == 0 {
            let mut c = AttentionControl::zeroed_message();
            c.goal_region = 4;
            c.fovea = 4;
            c.goal_distance = args.config.cognition.goal_distance;
            c.stamp(episode, 0);
            c
        } else {
            // The control cognition sent with the command that made this frame.
            loop {
                let c = controls.receive_timeout(ep, Duration::from_secs(30), stop)?;
                c.check()?;
                if (c.header.episode, c.header.step) == (episode, step - 1) {
                    break *c;
                }
            }
        };
        salience.send_with(|s| codelet.process((&frame, &control), s))??;
    }
}

fn cognition(ep: &Endpoint, args: &ActorArgs, stop: Option<&AtomicBool>) -> Result<()> {
    let cfg = &args.config;
    let stage = cfg.stage;
    let memory = match &args.memory {
        Some(p) => ProceduralMemory::load_for_stage(p, stage)?,
        None => ProceduralMemory::new(stage, actions::count(stage)),
    };
    let cognition = Cognition::new(&cfg.cognition, stage, memory, Mode::Train)?;
    let mut codelet = CognitionCodelet::new(cognition, cfg.training.episodes, cfg.training.seed);
    let inbox = ep.inbox::<Salience>()?;
    let commands = ep.outbox::<Command>()?;
    let controls = ep.outbox::<AttentionControl>()?;
    let logs = ep.outbox::<StepLog>()?;
    let _hello = hello(ep, ActorKind::Cognition)?;
    let (mut command, mut control, mut log) = (
        Command::zeroed_message(),
        AttentionControl::zeroed_message(),
        StepLog::zeroed_message(),
    );
    loop {
        let s = inbox.receive_timeout(ep, IDLE, stop)?;
        codelet.process(&s, (&mut command, &mut control, &mut log))?;
        if log.end == 0 {
            controls.send_copy(&control)?;
            commands.send_copy(&command)?;
        } else if let Some(p) = &args.checkpoint {
            let path = crate::train::checkpoint_path(p, log.header.episode);
            codelet.cognition().memory().save(&path)?;
        }
        logs.send_copy(&log)?;
    }
}

fn recorder(ep: &Endpoint, args: &ActorArgs, stop: Option<&AtomicBool>) -> Result<()> {
    let frames = ep.inbox::<Frame>()?;
    let salience = ep.inbox::<Salience>()?;
    let mut logs = ep.inbox::<StepLog>()?;
    logs.set_spin(Duration::ZERO);
    let _hello = hello(ep, ActorKind::Recorder)?;
    let mut counts = [0u64; 3];
    // One log per step: wake on it, then take whatever frames and maps came with it.
    let result = loop {
        match logs.receive_timeout(ep, IDLE, stop) {
            Ok(_) => counts[2] += 1,
            Err(e) => break e,
        }
        while frames.try_receive()?.is_some() {
            counts[0] += 1;
        }
        while salience.try_receive()?.is_some() {
            counts[1] += 1;
        }
    };
    tracing::info!(run = %args.run, frames = counts[0], salience = counts[1], logs = counts[2], "recorder counts");
    if matches!(result, IpcError::Interrupted) {
        Ok(())
    } else {
        bail!(result)
    }
}

/// Parses a run id: letters, digits, `-` and `_`, at most 40 characters.
pub fn check_run_id(run: &str) -> Result<()> {
    if run.is_empty()
        || run.len() > 40
        || !run
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(crate::InputError(format!(
            "run id `{run}`: use 1 to 40 letters, digits, `-` or `_`"
        )))
        .context("--run");
    }
    Ok(())
}
