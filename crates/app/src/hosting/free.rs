//! The free-running clock: every actor ticks at its own period (200 ms by default, as
//! CST codelets did, divided by a speed factor), takes the latest message of each input
//! (older ones are dropped; the recorder takes every one) and publishes. A tick with no new input is stale. The world
//! keeps moving whether or not a command arrived. Not deterministic, by nature.

use crate::hosting::actor::{ActorArgs, stats_file};
use crate::hosting::agent::Transport;
use crate::hosting::launcher::{STARTUP, start, unique_run_id};
use crate::store::config::StageConfig;
use crate::store::write_atomic;
use crate::store::{AppError, Context, IoContext, Result};
use marta_runtime::graph::Actor;
use marta_runtime::ipc::{Delivery, Endpoint};
use marta_runtime::messages::Hello;
use marta_runtime::node::{Clock, NodeStats};
use std::path::Path;
use std::time::Duration;

/// Runs the actors free for `seconds` and returns each one's stats.
pub fn run(
    cfg: &StageConfig,
    out: &Path,
    seconds: f64,
    period: Duration,
    threads: bool,
) -> Result<Vec<(Actor, NodeStats)>> {
    crate::store::folder::create_folder(out)?;
    let config_file = out.join("config.toml");
    write_atomic(&config_file, toml::to_string_pretty(cfg)?.as_bytes())?;
    marta_runtime::ipc::clean_dead_nodes();
    let run = unique_run_id("free");
    let launcher = Endpoint::for_actor(&run, Actor::Launcher, Delivery::LatestWins)?;
    let hellos = launcher.inbox::<Hello>()?;
    let args = ActorArgs {
        run: run.clone(),
        config: cfg.clone(),
        memory: None,
        checkpoints: None,
    };
    let codelets = Actor::codelets(true);
    for &a in &codelets {
        // A leftover from an earlier run must not pass for this one's.
        let _ = std::fs::remove_file(stats_file(out, a));
    }
    let transport = if threads {
        Transport::Threads
    } else {
        Transport::Processes
    };
    let mut actors = start(
        transport,
        &codelets,
        &args,
        &config_file,
        Clock::Free(period),
        Some(out),
    )?;
    if let Err(e) = actors.wait_until_up(&launcher, &hellos, &codelets, STARTUP) {
        actors.stop();
        return Err(e.into());
    }
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let errors = actors.stop();
    if let Some(e) = errors.first() {
        return Err(AppError::Failed(format!(
            "a free-running actor failed: {e}"
        )));
    }
    let mut all = Vec::new();
    for a in codelets {
        let file = stats_file(out, a);
        let text = std::fs::read_to_string(&file)
            .about(&file, || format!("the {} actor left no stats", a.name()))?;
        all.push((a, NodeStats::parse(&text).context("unreadable stats")?));
    }
    Ok(all)
}

/// The counts of a free-running run as a table.
pub fn table(stats: &[(Actor, NodeStats)]) -> String {
    let mut t = format!(
        "{:<10} {:>9} {:>10} {:>10} {:>8} {:>8} {:>9}\n",
        "actor", "ticks/s", "processed", "stale", "dropped", "episodes", "ticks"
    );
    for (a, s) in stats {
        t += &format!(
            "{:<10} {:>9.1} {:>10} {:>10} {:>8} {:>8} {:>9}\n",
            a.name(),
            s.ticks as f64 / s.seconds.max(1e-9),
            s.processed,
            s.stale,
            s.dropped,
            s.episodes,
            s.ticks
        );
    }
    t
}
