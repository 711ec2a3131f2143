//! The launcher of the iceoryx2 transports: starts the actors (processes or threads),
//! waits until all are up, drives the episodes in lockstep and supervises. If an actor
//! dies it kills the others, removes the dead nodes' files, restarts everything with
//! cognition's checkpoint (written at every episode end), and reruns the interrupted
//! episode. Every episode is seeded on its own, so the finished run is bit-identical to
//! one that was never interrupted.

use crate::actors::{self, ActorArgs, ActorKind};
use crate::config::StageConfig;
use crate::train::{TrainOutcome, Transport};
use anyhow::{Context, Result, bail};
use marta_cognition::memory::ProceduralMemory;
use marta_runtime::EpisodeSummary;
use marta_runtime::ipc::{Delivery, Endpoint, IpcError, clean_dead_nodes};
use marta_runtime::messages::{Command, Hello, Message, StepLog, command_kind};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Longest a step may take before the launcher checks on its actors.
const POLL: Duration = Duration::from_millis(100);
/// Longest the actors may take to start.
const STARTUP: Duration = Duration::from_secs(60);

enum Actors {
    Processes(Vec<Child>),
    Threads(Vec<std::thread::JoinHandle<Result<()>>>, Arc<AtomicBool>),
}

impl Actors {
    /// Whether one of them has died.
    fn any_dead(&mut self) -> bool {
        match self {
            Actors::Processes(children) => children
                .iter_mut()
                .any(|c| !matches!(c.try_wait(), Ok(None))),
            Actors::Threads(handles, _) => handles.iter().any(|h| h.is_finished()),
        }
    }

    /// Stops them all: SIGTERM and a grace period for processes, the stop flag for
    /// threads; then SIGKILL for whatever is left.
    fn stop(self) {
        match self {
            Actors::Processes(mut children) => {
                for c in &children {
                    terminate(c.id());
                }
                let deadline = Instant::now() + Duration::from_secs(5);
                for c in &mut children {
                    while matches!(c.try_wait(), Ok(None)) && Instant::now() < deadline {
                        std::thread::sleep(Duration::from_millis(10));
                    }
                    let _ = c.kill();
                    let _ = c.wait();
                }
            }
            Actors::Threads(handles, flag) => {
                flag.store(true, Ordering::SeqCst);
                for h in handles {
                    let _ = h.join();
                }
            }
        }
    }

    /// Process ids, for tests that kill an actor.
    fn pids(&self) -> Vec<u32> {
        match self {
            Actors::Processes(c) => c.iter().map(|c| c.id()).collect(),
            Actors::Threads(..) => Vec::new(),
        }
    }
}

/// Sends SIGTERM (the actors' nodes turn it into a clean exit).
fn terminate(pid: u32) {
    let _ = std::process::Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status();
}

fn spawn(transport: Transport, args: &ActorArgs, config_file: &Path) -> Result<Actors> {
    match transport {
        Transport::Processes => {
            let exe = std::env::current_exe().context("cannot find the marta executable")?;
            let mut children = Vec::new();
            for kind in ActorKind::ALL {
                let mut c = std::process::Command::new(&exe);
                c.args(["actor", kind.name(), "--run", &args.run, "--config"])
                    .arg(config_file)
                    .stdin(Stdio::null());
                if kind == ActorKind::Cognition {
                    if let Some(m) = &args.memory {
                        c.arg("--memory").arg(m);
                    }
                    if let Some(p) = &args.checkpoint {
                        c.arg("--checkpoint").arg(p);
                    }
                }
                children.push(
                    c.spawn()
                        .with_context(|| format!("cannot start the {} actor", kind.name()))?,
                );
            }
            Ok(Actors::Processes(children))
        }
        Transport::Threads => {
            let flag = Arc::new(AtomicBool::new(false));
            let mut handles = Vec::new();
            for kind in ActorKind::ALL {
                let (a, f) = (args.clone(), Arc::clone(&flag));
                handles.push(
                    std::thread::Builder::new()
                        .name(kind.name().into())
                        .stack_size(32 << 20)
                        .spawn(move || actors::run(kind, &a, Some(&f)))?,
                );
            }
            Ok(Actors::Threads(handles, flag))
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

/// Like [`run`]; with `resume`, continues a stopped run from its checkpoint.
pub fn run_resumable(
    cfg: &StageConfig,
    out: &Path,
    from: Option<&Path>,
    transport: Transport,
    mut hook: Option<EpisodeHook<'_>>,
    resume: bool,
) -> Result<TrainOutcome> {
    let stage = cfg.stage;
    let mut dir = crate::train::RunDir::open(cfg, out, from, resume)?;
    let config_file = out.join("config.toml");
    let checkpoint = dir.checkpoint.clone();
    let metrics_path = dir.metrics_path.clone();
    let run_id = format!(
        "r{}x{}",
        std::process::id(),
        Instant::now().elapsed().as_nanos() % 1000 + u128::from(rand_suffix())
    );
    let cleaned = clean_dead_nodes();
    if cleaned > 0 {
        tracing::info!(cleaned, "removed the files of dead iceoryx2 nodes");
    }
    let launcher = Endpoint::new(&run_id, "launcher", Delivery::Lossless)?;
    let commands = launcher.outbox::<Command>()?;
    let mut logs = launcher.inbox::<StepLog>()?;
    logs.set_spin(Duration::ZERO);
    let hellos = launcher.inbox::<Hello>()?;

    let episodes = cfg.training.episodes;
    let mut summaries: Vec<EpisodeSummary> = std::mem::take(&mut dir.done);
    let start_memory = dir.start_memory.clone();
    let metrics = &mut dir.metrics;
    let progress = crate::progress::bar(stage, episodes, summaries.len() as u32);
    let mut restarts = 0u32;
    let mut busy = Duration::ZERO;
    let mut total_steps = 0u64;
    'restart: loop {
        // The checkpoint of the last episode in metrics.csv (a newer one may exist if an
        // actor died between saving it and the launcher writing the row; it is redone).
        let memory: Option<PathBuf> = if !summaries.is_empty() {
            Some(crate::train::checkpoint_path(
                &checkpoint,
                summaries.len() as u32,
            ))
        } else {
            start_memory.clone()
        };
        let args = ActorArgs {
            run: run_id.clone(),
            config: cfg.clone(),
            memory,
            checkpoint: Some(checkpoint.clone()),
        };
        let mut actors = spawn(transport, &args, &config_file)?;
        // Wait for every actor's hello.
        let mut up = [false; 4];
        let deadline = Instant::now() + STARTUP;
        while up.iter().any(|u| !u) {
            if Instant::now() > deadline || actors.any_dead() {
                actors.stop();
                bail!("the actors did not all start (up: {up:?})");
            }
            if let Ok(h) = hellos.receive_timeout(&launcher, POLL, None)
                && let Some(u) = up.get_mut(h.actor as usize)
            {
                *u = true;
            }
        }
        while logs.try_receive()?.is_some() {}
        for episode in summaries.len() as u32 + 1..=episodes {
            let mut reset = Command::boxed();
            reset.kind = command_kind::RESET;
            reset.seed = marta_cognition::episode_seed(cfg.training.seed ^ 0x5157, stage, episode);
            reset.stamp(episode, 0);
            let episode_start = Instant::now();
            commands.send_copy(&reset)?;
            if let Some(h) = hook.as_mut() {
                h(episode, &actors.pids());
            }
            let mut summary = EpisodeSummary::new(episode);
            loop {
                match logs.receive_timeout(&launcher, POLL, None) {
                    Ok(log) => {
                        log.check()?;
                        if log.header.episode != episode {
                            continue;
                        }
                        if summary.add(&log) {
                            break;
                        }
                    }
                    Err(IpcError::Timeout { .. }) => {
                        if actors.any_dead() {
                            tracing::warn!(
                                episode,
                                "an actor died; restarting from the last checkpoint"
                            );
                            actors.stop();
                            clean_dead_nodes();
                            restarts += 1;
                            if restarts > 20 {
                                bail!("actors died {restarts} times; giving up");
                            }
                            continue 'restart;
                        }
                    }
                    Err(IpcError::Interrupted) => {
                        actors.stop();
                        metrics.sync_all()?;
                        return Err(crate::Interrupted(format!(
                            "interrupted during episode {episode}; {} episodes are in {} and their memory in {}",
                            summaries.len(),
                            metrics_path.display(),
                            crate::train::checkpoint_path(&checkpoint, summaries.len() as u32).display()
                        ))
                        .into());
                    }
                    Err(e) => {
                        actors.stop();
                        return Err(e.into());
                    }
                }
            }
            busy += episode_start.elapsed();
            total_steps += u64::from(summary.steps);
            let rows = ProceduralMemory::load(&crate::train::checkpoint_path(&checkpoint, episode))
                .map(|m| m.len())
                .unwrap_or(0);
            crate::train::write_metrics_row(metrics, stage, &summary, rows)?;
            crate::train::retire_checkpoint(&checkpoint, episode);
            crate::progress::advance(
                &progress,
                &summary,
                total_steps as f64 / busy.as_secs_f64().max(1e-9),
            );
            summaries.push(summary);
        }
        let mut stop = Command::boxed();
        stop.kind = command_kind::SHUTDOWN;
        stop.stamp(0, 0);
        let _ = commands.send_copy(&stop);
        actors.stop();
        break;
    }
    progress.finish_and_clear();
    metrics.sync_all()?;
    let memory_path = out.join(format!("stage{stage}.qmem"));
    ProceduralMemory::load(&crate::train::checkpoint_path(&checkpoint, episodes))?
        .save(&memory_path)?;
    tracing::info!(restarts, "run finished");
    Ok(TrainOutcome {
        episodes: summaries,
        memory: memory_path,
        steps_per_second: total_steps as f64 / busy.as_secs_f64(),
        restarts,
    })
}

/// A little entropy for run ids, so parallel runs never share services.
fn rand_suffix() -> u32 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    t ^ std::process::id().rotate_left(16)
}
