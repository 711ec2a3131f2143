//! The launcher of the iceoryx2 transports: starts the graph's actors (processes or
//! threads), waits until all are up, drives the episodes in lockstep and supervises.
//! If an actor dies it stops the others, removes the dead nodes' files, restarts
//! everything with cognition's checkpoint (written at every episode end), and reruns
//! the interrupted episode. Every episode is seeded on its own, so the finished run is
//! bit-identical to one that was never interrupted.

use crate::hosting::actors::{self, ActorArgs};
use crate::hosting::agent::{TrainOutcome, Transport, rate, world_seed};
use crate::store::config::StageConfig;
use crate::store::run::{RunDir, checkpoint_path, memory_path};
use anyhow::{Result, bail};
use marta_cognition::memory::ProceduralMemory;
use marta_runtime::EpisodeSummary;
use marta_runtime::graph::Actor;
use marta_runtime::ipc::{
    Delivery, Endpoint, Inbox, Outbox, Payload, ReceiveError, clean_dead_nodes, is_interrupted,
};
use marta_runtime::messages::{Command, Hello, Message, StepLog};
use marta_runtime::node::Clock;
use marta_runtime::supervise::{Actors, Spawn, ThreadBody};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Longest a step may take before the launcher checks on its actors.
const POLL: Duration = Duration::from_millis(100);
/// Longest the running actors may go without a message before the launcher restarts
/// them (a step takes milliseconds, even on a loaded machine).
const STALL: Duration = Duration::from_secs(120);
/// Longest the actors may take to start.
pub const STARTUP: Duration = Duration::from_secs(60);

/// The command line of `actor` as a `marta actor` process on `clock`; free-running
/// actors write their counts to `stats/<actor>.txt`.
pub fn actor_command(
    (program, prefix): &(PathBuf, Vec<OsString>),
    actor: Actor,
    args: &ActorArgs,
    config_file: &Path,
    clock: Clock,
    stats: Option<&Path>,
) -> std::process::Command {
    let mut c = std::process::Command::new(program);
    c.args(prefix)
        .args(["actor", actor.name(), "--run", &args.run, "--config"])
        .arg(config_file)
        .stdin(Stdio::null());
    // The config file cannot hold the pin; the variable carries it to the process.
    if let Some(b) = args.config.render.pin {
        c.env(marta_sim::render::BACKEND_ENV, b.name());
    }
    // Cognition loads and writes the memory; the recorder stores it with each file.
    if matches!(actor, Actor::Cognition | Actor::Recorder) {
        if let Some(m) = &args.memory {
            c.arg("--memory").arg(m);
        }
        if let Some(p) = &args.checkpoints {
            c.arg("--checkpoints").arg(p);
        }
    }
    if let Clock::Free(period) = clock {
        c.args([
            "--clock",
            "free",
            "--period-us",
            &period.as_micros().to_string(),
        ]);
        if let Some(dir) = stats {
            c.arg("--stats")
                .arg(crate::hosting::actors::stats_file(dir, actor));
        }
    }
    c
}

/// Starts the codelet actors `codelets` on `transport`.
pub fn start(
    transport: Transport,
    codelets: &[Actor],
    args: &ActorArgs,
    config_file: &Path,
    clock: Clock,
    stats: Option<&Path>,
) -> Result<Actors> {
    match transport {
        Transport::Processes => {
            let program = crate::hosting::marta_program()?;
            let command = |a: Actor| actor_command(&program, a, args, config_file, clock, stats);
            Ok(Actors::spawn(&Spawn::Processes(&command), codelets)?)
        }
        Transport::Threads => {
            let (a, dir) = (args.clone(), stats.map(Path::to_path_buf));
            let body: ThreadBody = Arc::new(move |actor, stop| {
                let r = actors::run(actor, &a, clock, Some(stop))?;
                if let Some(d) = &dir {
                    crate::hosting::actors::write_stats(
                        &crate::hosting::actors::stats_file(d, actor),
                        &r,
                    )?;
                }
                Ok(())
            });
            Ok(Actors::spawn(&Spawn::Threads(body), codelets)?)
        }
        Transport::Inproc => bail!("the inproc transport has no launcher"),
    }
}

/// A hook for tests: called with the actors' pids after each episode starts.
pub type EpisodeHook<'a> = &'a mut dyn FnMut(u32, &[u32]);

/// Trains over iceoryx2; `hook` (tests) sees each episode's number and the actor pids.
pub fn run(
    cfg: &StageConfig,
    out: &Path,
    from: Option<&Path>,
    transport: Transport,
    hook: Option<EpisodeHook<'_>>,
) -> Result<TrainOutcome> {
    run_resumable(cfg, out, from, transport, hook, false)
}

/// The launcher's own ports.
struct Ports {
    ep: Endpoint,
    commands: Outbox<Command>,
    logs: Inbox<StepLog>,
    hellos: Inbox<Hello>,
}

impl Ports {
    fn open(run: &str) -> Result<Self> {
        let ep = Endpoint::for_actor(run, Actor::Launcher, Delivery::Lossless)?;
        let commands = ep.outbox::<Command>()?;
        let mut logs = ep.inbox::<StepLog>()?;
        logs.set_spin(marta_runtime::spin::Spin::never());
        let hellos = ep.inbox::<Hello>()?;
        Ok(Self {
            ep,
            commands,
            logs,
            hellos,
        })
    }
}

/// How one episode over the actors ended.
enum Episode {
    Done(EpisodeSummary),
    /// An actor died or the actors stopped making progress: restart.
    Restart(&'static str),
}

/// Runs one episode: sends its `Begin`, sums the step logs until the last, then, when
/// the run records, waits for the recorder to say the episode's file is final. Only
/// then is it done, so that a restart never skips an episode whose recording was cut.
fn episode(
    cfg: &StageConfig,
    ports: &Ports,
    actors: &mut Actors,
    episode: u32,
    hook: &mut Option<EpisodeHook<'_>>,
) -> Result<Episode> {
    ports
        .commands
        .send_copy(&Command::begin(episode, world_seed(cfg, episode)))?;
    if let Some(h) = hook.as_mut() {
        h(episode, &actors.pids());
    }
    let mut summary = EpisodeSummary::new(episode);
    let ended = until(ports, &ports.logs, actors, |log| {
        log.check()?;
        Ok(log.header.episode == episode && summary.add(log)?)
    })?;
    if let Some(why) = ended {
        return Ok(Episode::Restart(why));
    }
    if !cfg.record.active() {
        return Ok(Episode::Done(summary));
    }
    let settled = until(ports, &ports.hellos, actors, |h| {
        Ok(h.check().is_ok()
            && Actor::from_code(h.actor) == Some(Actor::Recorder)
            && h.header.episode == episode)
    })?;
    Ok(settled.map_or(Episode::Done(summary), Episode::Restart))
}

/// Receives from `inbox` until `done` holds (`None`), or says why to restart: an
/// actor died, or nothing came for [`STALL`] while they all ran.
fn until<T: Payload>(
    ports: &Ports,
    inbox: &Inbox<T>,
    actors: &mut Actors,
    mut done: impl FnMut(&T) -> Result<bool>,
) -> Result<Option<&'static str>> {
    let mut last = Instant::now();
    loop {
        match inbox.receive_timeout(&ports.ep, POLL, None) {
            Ok(m) => {
                last = Instant::now();
                if done(&m)? {
                    return Ok(None);
                }
            }
            Err(ReceiveError::Timeout { .. }) if actors.any_dead() => {
                return Ok(Some("an actor died"));
            }
            Err(ReceiveError::Timeout { .. }) if last.elapsed() > STALL => {
                return Ok(Some("the actors made no progress"));
            }
            Err(ReceiveError::Timeout { .. }) => {}
            Err(e) => return Err(e.into()),
        }
    }
}

/// Starts the lockstep actors and waits until they are all up.
fn start_lockstep(
    transport: Transport,
    args: &ActorArgs,
    out: &Path,
    ports: &Ports,
) -> Result<Actors> {
    let codelets = Actor::codelets(args.config.record.active());
    let mut actors = start(
        transport,
        codelets,
        args,
        &out.join("config.toml"),
        Clock::Lockstep,
        None,
    )?;
    if let Err(e) = actors.wait_until_up(&ports.ep, &ports.hellos, codelets, STARTUP) {
        actors.stop();
        return Err(e.into());
    }
    while ports.logs.try_receive()?.is_some() {}
    Ok(actors)
}

/// Like [`run`]; with `resume`, continues a stopped run from its checkpoint.
pub fn run_resumable(
    cfg: &StageConfig,
    out: &Path,
    from: Option<&Path>,
    transport: Transport,
    mut hook: Option<EpisodeHook<'_>>,
    resume: bool,
) -> Result<TrainOutcome> {
    let mut dir = RunDir::open(cfg, out, from, resume)?;
    let cfg = &dir.config(cfg);
    let run_id = unique_run_id("r");
    let cleaned = clean_dead_nodes();
    if cleaned > 0 {
        tracing::info!(cleaned, "removed the files of dead iceoryx2 nodes");
    }
    let ports = Ports::open(&run_id)?;
    let episodes = cfg.training.episodes;
    let progress = crate::store::progress::bar(cfg.stage, episodes, dir.done.len() as u32);
    let (mut restarts, mut busy, mut total_steps) = (0u32, Duration::ZERO, 0u64);
    'restart: loop {
        let args = ActorArgs {
            run: run_id.clone(),
            config: cfg.clone(),
            memory: dir.last_checkpoint(),
            checkpoints: Some(out.to_path_buf()),
        };
        let mut actors = start_lockstep(transport, &args, out, &ports)?;
        for k in dir.done.len() as u32 + 1..=episodes {
            let t = Instant::now();
            let s = match episode(cfg, &ports, &mut actors, k, &mut hook) {
                Ok(Episode::Done(s)) => s,
                Ok(Episode::Restart(why)) => {
                    tracing::warn!(episode = k, "{why}; restarting from the last checkpoint");
                    actors.stop();
                    clean_dead_nodes();
                    restarts += 1;
                    if restarts > 20 {
                        bail!("actors died {restarts} times; giving up");
                    }
                    continue 'restart;
                }
                Err(e) => {
                    actors.stop();
                    dir.sync()?;
                    return Err(interrupted_or(e, &dir));
                }
            };
            busy += t.elapsed();
            total_steps += u64::from(s.steps);
            let rows = ProceduralMemory::load(&checkpoint_path(out, k))
                .map(|m| m.len())
                .unwrap_or(0);
            dir.finish_episode(s, rows)?;
            crate::store::progress::advance(&progress, &s, rate(total_steps, busy));
        }
        let _ = ports.commands.send_copy(&Command::shutdown());
        actors.stop();
        break;
    }
    progress.finish_and_clear();
    dir.sync()?;
    let memory = memory_path(out, cfg.stage);
    ProceduralMemory::load(&checkpoint_path(out, episodes))?.save(&memory)?;
    tracing::info!(restarts, "run finished");
    Ok(TrainOutcome {
        episodes: dir.done,
        memory,
        steps_per_second: rate(total_steps, busy),
        restarts,
    })
}

/// An interruption becomes [`crate::store::Interrupted`], naming what the run kept.
fn interrupted_or(e: anyhow::Error, dir: &RunDir) -> anyhow::Error {
    if !e.chain().any(is_interrupted) {
        return e;
    }
    let n = dir.done.len() as u32;
    crate::store::Interrupted(format!(
        "interrupted during episode {}; {n} episodes are in {} and their memory in {}",
        n + 1,
        dir.dir.join("metrics.csv").display(),
        checkpoint_path(&dir.dir, n).display()
    ))
    .into()
}

/// A run id no other run on this machine has at the same time.
pub fn unique_run_id(prefix: &str) -> String {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("{prefix}{}x{}", std::process::id(), t % 1_000_000)
}
