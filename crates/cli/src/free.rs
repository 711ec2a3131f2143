//! The free-running clock: every actor ticks at its own period (200 ms by default, as
//! CST codelets did, divided by a speed factor), takes the latest message of each input
//! (older ones are dropped) and publishes. A tick with no new input is stale. The world
//! keeps moving whether or not a command arrived. Not deterministic, by nature.

use crate::actors::{ActorArgs, ActorKind, hello};
use crate::config::StageConfig;
use crate::viz::write_atomic;
use anyhow::{Context, Result, bail};
use marta_attention::codelet::AttentionCodelet;
use marta_cognition::codelet::CognitionCodelet;
use marta_cognition::memory::ProceduralMemory;
use marta_cognition::{Cognition, Mode, actions, episode_seed};
use marta_runtime::Codelet;
use marta_runtime::ipc::{Delivery, Endpoint, IpcError};
use marta_runtime::messages::{
    AttentionControl, Command, Frame, Hello, Message, Salience, StepLog, command_kind,
};
use marta_sim::codelet::SimCodelet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What one actor did while free-running.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FreeStats {
    /// Ticks.
    pub ticks: u64,
    /// Ticks that had new input and published.
    pub processed: u64,
    /// Ticks without new input.
    pub stale: u64,
    /// Messages skipped because a newer one had arrived.
    pub dropped: u64,
    /// Episodes begun (sim and cognition).
    pub episodes: u64,
    /// Seconds it ran.
    pub seconds: f64,
}

impl FreeStats {
    fn to_line(&self) -> String {
        format!(
            "ticks={} processed={} stale={} dropped={} episodes={} seconds={:.3}\n",
            self.ticks, self.processed, self.stale, self.dropped, self.episodes, self.seconds
        )
    }

    fn parse(text: &str) -> Option<Self> {
        let mut s = Self::default();
        for kv in text.split_whitespace() {
            let (k, v) = kv.split_once('=')?;
            match k {
                "ticks" => s.ticks = v.parse().ok()?,
                "processed" => s.processed = v.parse().ok()?,
                "stale" => s.stale = v.parse().ok()?,
                "dropped" => s.dropped = v.parse().ok()?,
                "episodes" => s.episodes = v.parse().ok()?,
                "seconds" => s.seconds = v.parse().ok()?,
                _ => return None,
            }
        }
        Some(s)
    }
}

/// The latest message of an inbox, counting the ones it skipped.
macro_rules! latest {
    ($inbox:expr, $stats:expr) => {{
        let mut newest = None;
        while let Some(m) = $inbox.try_receive()? {
            if newest.is_some() {
                $stats.dropped += 1;
            }
            newest = Some(*m);
        }
        newest
    }};
}

/// Runs one actor on the free-running clock until stopped; writes its stats to `stats`.
pub fn run_actor(
    kind: ActorKind,
    args: &ActorArgs,
    period: Duration,
    stats_file: &Path,
    stop: Option<&AtomicBool>,
) -> Result<()> {
    let ep = Endpoint::new(&args.run, kind.name(), Delivery::LatestWins)?;
    let mut stats = FreeStats::default();
    let started = Instant::now();
    let result = tick_loop(kind, &ep, args, period, stop, &mut stats);
    stats.seconds = started.elapsed().as_secs_f64();
    write_atomic(stats_file, stats.to_line().as_bytes())?;
    match result {
        Err(e) if matches!(e.downcast_ref::<IpcError>(), Some(IpcError::Interrupted)) => Ok(()),
        other => other,
    }
}

fn tick_loop(
    kind: ActorKind,
    ep: &Endpoint,
    args: &ActorArgs,
    period: Duration,
    stop: Option<&AtomicBool>,
    st: &mut FreeStats,
) -> Result<()> {
    let cfg = &args.config;
    let stopped = || stop.is_some_and(|f| f.load(Ordering::Relaxed));
    let mut next = Instant::now();
    let mut wait = |st: &mut FreeStats| -> Result<()> {
        next += period;
        let now = Instant::now();
        if next > now {
            ep.sleep(next - now)?;
        } else {
            next = now;
        }
        st.ticks += 1;
        if stopped() {
            return Err(IpcError::Interrupted.into());
        }
        Ok(())
    };
    match kind {
        ActorKind::Sim => {
            let mut sim = SimCodelet::new(&cfg.sim())?;
            let commands = ep.inbox::<Command>()?;
            let frames = ep.outbox::<Frame>()?;
            let _hello = hello(ep, kind)?;
            let (mut episode, mut step) = (1u32, 0u32);
            let mut cmd = Command::boxed();
            cmd.kind = command_kind::RESET;
            cmd.seed = episode_seed(cfg.training.seed ^ 0x5157, cfg.stage, episode);
            cmd.stamp(episode, 0);
            st.episodes = 1;
            loop {
                frames.send_with(|f| sim.process(&cmd, f))??;
                wait(st)?;
                match latest!(commands, st) {
                    Some(c) if c.kind == command_kind::RESET => {
                        episode = c.header.episode;
                        step = 0;
                        *cmd = c;
                        st.episodes += 1;
                        st.processed += 1;
                    }
                    Some(c) => {
                        *cmd = c;
                        cmd.header.episode = episode;
                        cmd.header.step = step;
                        step += 1;
                        st.processed += 1;
                    }
                    None => {
                        // No command this tick: hold the head, the world moves on.
                        cmd.kind = command_kind::STEP;
                        cmd.yaw_delta = 0.0;
                        cmd.pitch_delta = 0.0;
                        cmd.stamp(episode, step);
                        step += 1;
                        st.stale += 1;
                    }
                }
            }
        }
        ActorKind::Attention => {
            let mut att = AttentionCodelet::new(&cfg.attention)?;
            let frames = ep.inbox::<Frame>()?;
            let controls = ep.inbox::<AttentionControl>()?;
            let out = ep.outbox::<Salience>()?;
            let _hello = hello(ep, kind)?;
            let mut control = AttentionControl::boxed();
            control.goal_region = 4;
            control.fovea = 4;
            control.goal_distance = cfg.cognition.goal_distance;
            control.stamp(0, 0);
            let mut frame = Frame::boxed();
            loop {
                wait(st)?;
                if let Some(c) = latest!(controls, st) {
                    *control = c;
                }
                let mut fresh = false;
                while let Some(f) = frames.try_receive()? {
                    if fresh {
                        st.dropped += 1;
                    }
                    *frame = *f;
                    fresh = true;
                }
                if !fresh {
                    st.stale += 1;
                    continue;
                }
                out.send_with(|s| att.process((&frame, &control), s))??;
                st.processed += 1;
            }
        }
        ActorKind::Cognition => {
            let memory = match &args.memory {
                Some(p) => ProceduralMemory::load_for_stage(p, cfg.stage)?,
                None => ProceduralMemory::new(cfg.stage, actions::count(cfg.stage)),
            };
            let cognition = Cognition::new(&cfg.cognition, cfg.stage, memory, Mode::Train)?;
            let mut cog =
                CognitionCodelet::new(cognition, cfg.training.episodes, cfg.training.seed);
            let inbox = ep.inbox::<Salience>()?;
            let commands = ep.outbox::<Command>()?;
            let controls = ep.outbox::<AttentionControl>()?;
            let logs = ep.outbox::<StepLog>()?;
            let _hello = hello(ep, kind)?;
            let (mut command, mut control, mut log) = (
                Command::boxed(),
                AttentionControl::boxed(),
                StepLog::boxed(),
            );
            let mut salience = Salience::boxed();
            let mut ended_episode = 0u32;
            loop {
                wait(st)?;
                let mut fresh = false;
                while let Some(s) = inbox.try_receive()? {
                    if fresh {
                        st.dropped += 1;
                    }
                    *salience = *s;
                    fresh = true;
                }
                if !fresh || salience.header.episode == ended_episode {
                    st.stale += 1;
                    continue;
                }
                cog.process(&salience, (&mut command, &mut control, &mut log))?;
                st.processed += 1;
                logs.send_copy(&log)?;
                if log.end == 0 {
                    controls.send_copy(&control)?;
                    commands.send_copy(&command)?;
                } else {
                    // Ask the world for the next episode.
                    ended_episode = salience.header.episode;
                    let next = ended_episode + 1;
                    command.kind = command_kind::RESET;
                    command.seed = episode_seed(cfg.training.seed ^ 0x5157, cfg.stage, next);
                    command.stamp(next, 0);
                    commands.send_copy(&command)?;
                    st.episodes += 1;
                }
            }
        }
        ActorKind::Recorder => {
            let frames = ep.inbox::<Frame>()?;
            let salience = ep.inbox::<Salience>()?;
            let logs = ep.inbox::<StepLog>()?;
            let _hello = hello(ep, kind)?;
            loop {
                wait(st)?;
                let mut n = 0;
                while frames.try_receive()?.is_some() {
                    n += 1;
                }
                while salience.try_receive()?.is_some() {
                    n += 1;
                }
                while logs.try_receive()?.is_some() {
                    n += 1;
                }
                if n == 0 {
                    st.stale += 1;
                } else {
                    st.processed += n;
                }
            }
        }
    }
}

/// Runs the actors free for `seconds` and returns each one's stats.
pub fn run(
    cfg: &StageConfig,
    out: &Path,
    seconds: f64,
    period: Duration,
    threads: bool,
) -> Result<Vec<(ActorKind, FreeStats)>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let config_file = out.join("config.toml");
    write_atomic(&config_file, toml::to_string_pretty(cfg)?.as_bytes())?;
    marta_runtime::ipc::clean_dead_nodes();
    let run = format!("free{}", std::process::id());
    let launcher = Endpoint::new(&run, "launcher", Delivery::LatestWins)?;
    let hellos = launcher.inbox::<Hello>()?;
    let args = ActorArgs {
        run: run.clone(),
        config: cfg.clone(),
        memory: None,
        checkpoint: None,
    };
    let stats_file = |k: ActorKind| -> PathBuf { out.join(format!("free-{}.txt", k.name())) };
    let flag = Arc::new(AtomicBool::new(false));
    let mut children = Vec::new();
    let mut handles = Vec::new();
    for kind in ActorKind::ALL {
        let file = stats_file(kind);
        let _ = std::fs::remove_file(&file);
        if threads {
            let (a, f) = (args.clone(), Arc::clone(&flag));
            handles.push(
                std::thread::Builder::new()
                    .stack_size(32 << 20)
                    .spawn(move || run_actor(kind, &a, period, &file, Some(&f)))?,
            );
        } else {
            let exe = std::env::current_exe()?;
            children.push(
                std::process::Command::new(exe)
                    .args(["actor", kind.name(), "--run", &run, "--config"])
                    .arg(&config_file)
                    .args([
                        "--clock",
                        "free",
                        "--period-us",
                        &period.as_micros().to_string(),
                        "--stats",
                    ])
                    .arg(&file)
                    .spawn()?,
            );
        }
    }
    let mut up = 0;
    let deadline = Instant::now() + Duration::from_secs(60);
    while up < 4 {
        if Instant::now() > deadline {
            bail!("the free-running actors did not start");
        }
        if hellos
            .receive_timeout(&launcher, Duration::from_millis(100), None)
            .is_ok()
        {
            up += 1;
        }
    }
    std::thread::sleep(Duration::from_secs_f64(seconds));
    flag.store(true, Ordering::SeqCst);
    for h in handles {
        h.join()
            .map_err(|_| anyhow::anyhow!("an actor thread panicked"))??;
    }
    for c in &children {
        let _ = std::process::Command::new("kill")
            .args(["-TERM", &c.id().to_string()])
            .status();
    }
    for mut c in children {
        c.wait()?;
    }
    let mut all = Vec::new();
    for kind in ActorKind::ALL {
        let text = std::fs::read_to_string(stats_file(kind))
            .with_context(|| format!("the {} actor left no stats", kind.name()))?;
        all.push((kind, FreeStats::parse(&text).context("unreadable stats")?));
    }
    Ok(all)
}
