//! `marta train`: one stage, in lockstep with direct calls between the codelets.
//! A run directory holds the resolved config, `metrics.csv` (one row per episode,
//! appended and flushed as each episode ends) and the procedural memory.

use crate::InputError;
use crate::config::StageConfig;
use crate::viz::write_atomic;
use anyhow::{Context, Result};
use marta_attention::codelet::AttentionCodelet;
use marta_cognition::codelet::CognitionCodelet;
use marta_cognition::memory::ProceduralMemory;
use marta_cognition::{Cognition, Mode, actions};
use marta_runtime::{EpisodeSummary, Lockstep};
use marta_sim::codelet::SimCodelet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The header of `metrics.csv`.
pub const METRICS_HEADER: &str = "stage,episode,steps,reward,new_rows,epsilon,end,rows_total";

/// Appends one episode's row to `metrics.csv` and flushes it (every transport writes
/// the file through here, so the files compare byte for byte).
pub fn write_metrics_row(
    out: &mut impl Write,
    stage: u8,
    s: &EpisodeSummary,
    rows: usize,
) -> Result<()> {
    writeln!(
        out,
        "{stage},{},{},{},{},{:.4},{},{rows}",
        s.episode,
        s.steps,
        s.reward,
        s.new_rows,
        s.epsilon,
        end_name(s.end)
    )?;
    out.flush()?;
    tracing::info!(
        stage,
        episode = s.episode,
        steps = s.steps,
        reward = s.reward,
        end = end_name(s.end),
        "episode"
    );
    Ok(())
}

/// Names of the episode ends, by `StepLog::end` code.
pub fn end_name(code: u32) -> &'static str {
    match code {
        1 => "fell",
        2 => "joint-limit",
        3 => "no-salience",
        4 => "max-steps",
        _ => "running",
    }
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

/// Trains `cfg`'s stage into `out`, starting from `from` (a memory file) or from
/// scratch.
pub fn run(cfg: &StageConfig, out: &Path, from: Option<&Path>) -> Result<TrainOutcome> {
    let stage = cfg.stage;
    let memory = match from {
        Some(p) => {
            ProceduralMemory::load_for_stage(p, stage).map_err(|e| InputError(e.to_string()))?
        }
        None => ProceduralMemory::new(stage, actions::count(stage)),
    };
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the run folder {}", out.display()))?;
    write_atomic(
        &out.join("config.toml"),
        toml::to_string_pretty(cfg)?.as_bytes(),
    )?;
    let sim = SimCodelet::new(&cfg.sim())?;
    let attention = AttentionCodelet::new(&cfg.attention)?;
    let cognition = Cognition::new(&cfg.cognition, stage, memory, Mode::Train)?;
    let episodes = cfg.training.episodes;
    let mut lockstep = Lockstep::new(
        sim,
        attention,
        CognitionCodelet::new(cognition, episodes, cfg.training.seed),
    );

    let metrics_path = out.join("metrics.csv");
    let mut metrics = std::fs::File::create(&metrics_path)
        .with_context(|| format!("cannot create {}", metrics_path.display()))?;
    writeln!(metrics, "{METRICS_HEADER}")?;
    let mut busy = std::time::Duration::ZERO;
    let mut summaries = Vec::with_capacity(episodes as usize);
    let mut total_steps = 0u64;
    for episode in 1..=episodes {
        let seed = marta_cognition::episode_seed(cfg.training.seed ^ 0x5157, stage, episode);
        let t = Instant::now();
        let s = lockstep.run_episode(episode, seed, |_, _, _| {})?;
        busy += t.elapsed();
        total_steps += u64::from(s.steps);
        let rows = lockstep.cognition.cognition().memory().len();
        write_metrics_row(&mut metrics, stage, &s, rows)?;
        summaries.push(s);
    }
    metrics.sync_all()?;
    let memory_path = out.join(format!("stage{stage}.qmem"));
    lockstep.cognition.cognition().memory().save(&memory_path)?;
    Ok(TrainOutcome {
        episodes: summaries,
        memory: memory_path,
        steps_per_second: total_steps as f64 / busy.as_secs_f64(),
        restarts: 0,
    })
}

/// How the codelets talk.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// Direct calls in one thread, no IPC.
    Inproc,
    /// One thread per actor, over iceoryx2.
    Threads,
    /// One OS process per actor, over iceoryx2, supervised.
    Processes,
}
