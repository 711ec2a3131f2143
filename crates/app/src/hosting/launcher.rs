//! The launcher of the iceoryx2 transports: starts the graph's actors (processes or
//! threads), waits until all are up, drives the episodes in lockstep and supervises.
//! If an actor dies it stops the others, removes the dead nodes' files, restarts
//! everything with cognition's checkpoint (written at every episode end), and reruns
//! the interrupted episode. Every episode is seeded on its own, so the finished run is
//! bit-identical to one that was never interrupted.

use crate::hosting::actor::{self, ActorArgs, ActorRequest, ClockKind};
use crate::hosting::agent::{TrainOutcome, Transport, world_seed};
use crate::hosting::episodes::{Checkpoint, EpisodeLoop};
use crate::store::config::StageConfig;
use crate::store::{AppError, Result};
use marta_runtime::EpisodeSummary;
use marta_runtime::graph::Actor;
use marta_runtime::ipc::{
    Delivery, Endpoint, Inbox, Outbox, Payload, ReceiveError, clean_dead_nodes, is_interrupted,
};
use marta_runtime::messages::{Command, Hello, Message, Settled, StepLog};
use marta_runtime::node::Clock;
use marta_runtime::supervise::{Actors, Spawn, SuperviseError, ThreadBody};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Longest a step may take before the launcher checks on its actors.
const POLL: Duration = Duration::from_millis(100);
/// Longest the running actors may go without a message before the launcher restarts
/// them (a step takes milliseconds, even on a loaded machine).
const STALL: Duration = Duration::from_secs(120);
/// Longest the actors may take to start.
pub const STARTUP: Duration = Duration::from_secs(60);
/// Starts of a run's actors in which one ended before all had said hello, tried before
/// the run gives up: such an actor printed why, and the next start may not meet it.
const STARTS: u32 = 3;

/// Starts `actor` as a child process on `clock`, given its request; free-running
/// actors write their counts to `stats/<actor>.txt`.
pub fn start_actor_process(
    actor: Actor,
    args: &ActorArgs,
    config_file: &Path,
    clock: Clock,
    stats: Option<&Path>,
) -> std::io::Result<std::process::Child> {
    // Cognition loads and writes the memory; the recorder stores it with each file.
    let memory = matches!(actor, Actor::Cognition | Actor::Recorder);
    let (clock_kind, period_us) = match clock {
        Clock::Lockstep => (ClockKind::Lockstep, 0),
        Clock::Free(p) => (ClockKind::Free, p.as_micros() as u64),
    };
    let request = ActorRequest {
        kind: actor,
        run: args.run.clone(),
        config: config_file.to_path_buf(),
        memory: args.memory.clone().filter(|_| memory),
        checkpoints: args.checkpoints.clone().filter(|_| memory),
        clock: clock_kind,
        period_us,
        stats: stats.map(|d| crate::hosting::actor::stats_file(d, actor)),
    };
    crate::hosting::child::spawn(&request, |c| {
        // The config file cannot hold the pin; the variable carries it to the process.
        if let Some(b) = args.config.render.pin {
            c.env(marta_sim::render::BACKEND_ENV, b.name());
        }
    })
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
            let start = |a: Actor| start_actor_process(a, args, config_file, clock, stats);
            Ok(Actors::spawn(&Spawn::Processes(&start), codelets)?)
        }
        Transport::Threads => {
            let (a, dir) = (args.clone(), stats.map(Path::to_path_buf));
            let body: ThreadBody = Arc::new(move |actor, stop| {
                let r = actor::run(actor, &a, clock, Some(stop))?;
                if let Some(d) = &dir {
                    crate::hosting::actor::write_stats(
                        &crate::hosting::actor::stats_file(d, actor),
                        &r,
                    )?;
                }
                Ok(())
            });
            Ok(Actors::spawn(&Spawn::Threads(body), codelets)?)
        }
        Transport::Inproc => Err(AppError::Failed(
            "the inproc transport has no launcher".to_string(),
        )),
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
    settled: Inbox<Settled>,
    hellos: Inbox<Hello>,
}

impl Ports {
    fn open(run: &str) -> Result<Self> {
        let ep = Endpoint::for_actor(run, Actor::Launcher, Delivery::Lossless)?;
        let commands = ep.outbox::<Command>()?;
        let mut logs = ep.inbox::<StepLog>()?;
        logs.set_spin(marta_runtime::spin::Spin::never());
        let settled = ep.inbox::<Settled>()?;
        let hellos = ep.inbox::<Hello>()?;
        Ok(Self {
            ep,
            commands,
            logs,
            settled,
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
    let settled = until(ports, &ports.settled, actors, |s| {
        s.check()?;
        Ok(Actor::from_code(s.actor) == Some(Actor::Recorder) && s.header.episode == episode)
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
    let config = out.join("config.toml");
    let mut actors = start(transport, &codelets, args, &config, Clock::Lockstep, None)?;
    let mut starts = 1;
    loop {
        match actors.wait_until_up(&ports.ep, &ports.hellos, &codelets, STARTUP) {
            Ok(()) => break,
            Err(e @ SuperviseError::DiedStarting { .. }) if starts < STARTS => {
                // A Ctrl-C ends the actors too: that is a stop, not a start to try again.
                ports.ep.sleep(Duration::ZERO)?;
                tracing::warn!("{e}; starting the actors again");
                actors.stop();
                clean_dead_nodes();
                // What the stopped actors said must not count as the new ones' hellos.
                while ports.hellos.try_receive()?.is_some() {}
                starts += 1;
                actors = start(transport, &codelets, args, &config, Clock::Lockstep, None)?;
            }
            Err(e) => {
                actors.stop();
                return Err(e.into());
            }
        }
    }
    while ports.logs.try_receive()?.is_some() {}
    Ok(actors)
}

/// Whether `e` is a transport's stop (Ctrl-C, SIGTERM), itself or among its causes.
fn stopped(e: &AppError) -> bool {
    if let AppError::Context { source, .. } = e {
        return stopped(source);
    }
    let mut next = e.wrapped();
    while let Some(cause) = next {
        if is_interrupted(cause) {
            return true;
        }
        next = cause.source();
    }
    false
}

/// `e`, or, when it is a stop (Ctrl-C) before an episode began, what the run kept.
fn or_interrupted(run: &mut EpisodeLoop, e: AppError) -> AppError {
    if stopped(&e) {
        run.interrupted(false)
    } else {
        e
    }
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
    let mut run = EpisodeLoop::open(cfg, out, from, resume, true)?;
    let cfg = &run.config().clone();
    let run_id = unique_run_id("r");
    let cleaned = clean_dead_nodes();
    if cleaned > 0 {
        tracing::info!(cleaned, "removed the files of dead iceoryx2 nodes");
    }
    let ports = Ports::open(&run_id).map_err(|e| or_interrupted(&mut run, e))?;
    let mut restarts = 0u32;
    'restart: loop {
        let args = ActorArgs {
            run: run_id.clone(),
            config: cfg.clone(),
            memory: run.dir.last_checkpoint(),
            checkpoints: Some(out.to_path_buf()),
        };
        let mut actors = start_lockstep(transport, &args, out, &ports)
            .map_err(|e| or_interrupted(&mut run, e))?;
        while let Some(k) = run.next() {
            let t = Instant::now();
            let s = match episode(cfg, &ports, &mut actors, k, &mut hook) {
                Ok(Episode::Done(s)) => s,
                Ok(Episode::Restart(why)) => {
                    tracing::warn!(episode = k, "{why}; restarting from the last checkpoint");
                    actors.stop();
                    clean_dead_nodes();
                    restarts += 1;
                    if restarts > 20 {
                        return Err(AppError::Failed(format!(
                            "actors died {restarts} times; giving up"
                        )));
                    }
                    continue 'restart;
                }
                Err(e) => {
                    actors.stop();
                    if stopped(&e) {
                        return Err(run.interrupted(true));
                    }
                    run.dir.sync()?;
                    return Err(e);
                }
            };
            run.finish(s, Checkpoint::Written, t.elapsed())?;
        }
        let _ = ports.commands.send_copy(&Command::shutdown());
        actors.stop();
        break;
    }
    tracing::info!(restarts, "run finished");
    run.close(None, restarts)?
        .ok_or_else(|| AppError::Failed(format!("the run in {} ended early", out.display())))
}

/// A run id no other run on this machine has at the same time: the process id, the
/// clock (for a process id used again) and a count of the ids this process made, since
/// a curriculum's arms start their runs at once and a coarse clock gives both one time.
pub fn unique_run_id(prefix: &str) -> String {
    static MADE: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let made = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    run_id(prefix, std::process::id(), t, made)
}

/// The run id of [`unique_run_id`] from its parts.
fn run_id(prefix: &str, pid: u32, nanos: u32, made: u32) -> String {
    format!("{prefix}{pid}x{}n{made}", nanos % 1_000_000)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_runs_started_in_one_instant_by_one_process_get_different_ids() {
        assert_ne!(run_id("r", 7, 5, 0), run_id("r", 7, 5, 1));
        let ids: Vec<String> = std::thread::scope(|s| {
            let a = s.spawn(|| unique_run_id("r"));
            let b = s.spawn(|| unique_run_id("r"));
            vec![a.join().unwrap(), b.join().unwrap()]
        });
        assert_ne!(ids[0], ids[1]);
        for id in &ids {
            actor::check_run_id(id).unwrap();
        }
    }
}
