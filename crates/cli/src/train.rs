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
    run_resumable(cfg, out, from, false)
}

/// A run folder opened for training: the metrics file to append to, the episodes
/// already done (when resuming) and the memory to start from.
pub struct RunDir {
    /// `metrics.csv`, positioned at its end.
    pub metrics: std::fs::File,
    /// Its path.
    pub metrics_path: PathBuf,
    /// Episodes already in `metrics.csv`.
    pub done: Vec<EpisodeSummary>,
    /// The memory the first episode to run starts from.
    pub start_memory: Option<PathBuf>,
    /// The base name of the checkpoints (see [`checkpoint_path`]).
    pub checkpoint: PathBuf,
}

/// The checkpoint written when `episode` ended: one file per episode, so that the
/// checkpoint matching the episodes in `metrics.csv` always exists, whenever a run
/// stops (the one before is removed only after the newer row is written).
pub fn checkpoint_path(base: &Path, episode: u32) -> PathBuf {
    base.with_file_name(format!("checkpoint-{episode}.qmem"))
}

/// Removes every `checkpoint-*.qmem` beside `base`.
fn remove_checkpoints(base: &Path) {
    let Some(dir) = base.parent() else { return };
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with("checkpoint-") && name.ends_with(".qmem") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// After row `episode` is written: the checkpoint before it is no longer needed.
pub fn retire_checkpoint(base: &Path, episode: u32) {
    if episode > 1 {
        let _ = std::fs::remove_file(checkpoint_path(base, episode - 1));
    }
}

fn end_code(name: &str) -> Option<u32> {
    (0..=4).find(|c| end_name(*c) == name)
}

impl RunDir {
    /// Creates the run folder (or, with `resume`, reopens it after checking that it is
    /// a run of this very configuration).
    pub fn open(cfg: &StageConfig, out: &Path, from: Option<&Path>, resume: bool) -> Result<Self> {
        if let Some(p) = from {
            // Fail early, naming the file, before anything is written.
            ProceduralMemory::load_for_stage(p, cfg.stage)
                .map_err(|e| InputError(e.to_string()))?;
        }
        let config_path = out.join("config.toml");
        let metrics_path = out.join("metrics.csv");
        let checkpoint = out.join("checkpoint.qmem");
        let resolved = toml::to_string_pretty(cfg)?;
        if !resume {
            std::fs::create_dir_all(out)
                .with_context(|| format!("cannot create the run folder {}", out.display()))?;
            write_atomic(&config_path, resolved.as_bytes())?;
            remove_checkpoints(&checkpoint);
            let mut metrics = std::fs::File::create(&metrics_path)
                .with_context(|| format!("cannot create {}", metrics_path.display()))?;
            writeln!(metrics, "{METRICS_HEADER}")?;
            return Ok(Self {
                metrics,
                metrics_path,
                done: Vec::new(),
                start_memory: from.map(Path::to_path_buf),
                checkpoint,
            });
        }
        let not_a_run =
            |why: &str| InputError(format!("{}: not a run to resume ({why})", out.display()));
        let stored =
            StageConfig::load(&config_path).map_err(|_| not_a_run("no readable config.toml"))?;
        if toml::to_string_pretty(&stored)? != resolved {
            return Err(InputError(format!(
                "{}: the run was made with another configuration; resume it with its own config.toml",
                out.display()
            ))
            .into());
        }
        let text =
            std::fs::read_to_string(&metrics_path).map_err(|_| not_a_run("no metrics.csv"))?;
        let mut lines = text.lines();
        if lines.next() != Some(METRICS_HEADER) {
            return Err(not_a_run("metrics.csv has another header").into());
        }
        let mut done = Vec::new();
        for (i, l) in lines.enumerate() {
            let f: Vec<&str> = l.split(',').collect();
            let bad = || {
                InputError(format!(
                    "{}: line {} is malformed",
                    metrics_path.display(),
                    i + 2
                ))
            };
            if f.len() != 8 {
                return Err(bad().into());
            }
            done.push(EpisodeSummary {
                episode: f[1].parse().map_err(|_| bad())?,
                steps: f[2].parse().map_err(|_| bad())?,
                reward: f[3].parse().map_err(|_| bad())?,
                new_rows: f[4].parse().map_err(|_| bad())?,
                epsilon: f[5].parse().map_err(|_| bad())?,
                end: end_code(f[6]).ok_or_else(bad)?,
            });
        }
        let start_memory = if done.is_empty() {
            from.map(Path::to_path_buf)
        } else {
            let last = checkpoint_path(&checkpoint, done.len() as u32);
            ProceduralMemory::load_for_stage(&last, cfg.stage)
                .map_err(|e| InputError(e.to_string()))?;
            Some(last)
        };
        let metrics = std::fs::OpenOptions::new()
            .append(true)
            .open(&metrics_path)
            .with_context(|| format!("cannot append to {}", metrics_path.display()))?;
        tracing::info!(done = done.len(), "resuming");
        Ok(Self {
            metrics,
            metrics_path,
            done,
            start_memory,
            checkpoint,
        })
    }
}

/// Trains `cfg`'s stage into `out` in one process; with `resume`, continues a run that
/// was stopped, from its checkpoint. The result is the same as an uninterrupted run.
pub fn run_resumable(
    cfg: &StageConfig,
    out: &Path,
    from: Option<&Path>,
    resume: bool,
) -> Result<TrainOutcome> {
    let stage = cfg.stage;
    let mut dir = RunDir::open(cfg, out, from, resume)?;
    let memory = match &dir.start_memory {
        Some(p) => {
            ProceduralMemory::load_for_stage(p, stage).map_err(|e| InputError(e.to_string()))?
        }
        None => ProceduralMemory::new(stage, actions::count(stage)),
    };
    let sim = SimCodelet::new(&cfg.sim())?;
    let attention = AttentionCodelet::new(&cfg.attention)?;
    let cognition = Cognition::new(&cfg.cognition, stage, memory, Mode::Train)?;
    let episodes = cfg.training.episodes;
    let mut lockstep = Lockstep::new(
        sim,
        attention,
        CognitionCodelet::new(cognition, episodes, cfg.training.seed),
    );
    let mut busy = std::time::Duration::ZERO;
    let mut summaries = std::mem::take(&mut dir.done);
    let mut total_steps = 0u64;
    let progress = crate::progress::bar(stage, episodes, summaries.len() as u32);
    for episode in summaries.len() as u32 + 1..=episodes {
        let seed = marta_cognition::episode_seed(cfg.training.seed ^ 0x5157, stage, episode);
        let t = Instant::now();
        let s = lockstep.run_episode(episode, seed, |_, _, _| {})?;
        busy += t.elapsed();
        total_steps += u64::from(s.steps);
        let memory = lockstep.cognition.cognition().memory();
        memory.save(&checkpoint_path(&dir.checkpoint, episode))?;
        write_metrics_row(&mut dir.metrics, stage, &s, memory.len())?;
        retire_checkpoint(&dir.checkpoint, episode);
        crate::progress::advance(
            &progress,
            &s,
            total_steps as f64 / busy.as_secs_f64().max(1e-9),
        );
        summaries.push(s);
    }
    progress.finish_and_clear();
    dir.metrics.sync_all()?;
    let memory_path = out.join(format!("stage{stage}.qmem"));
    lockstep.cognition.cognition().memory().save(&memory_path)?;
    Ok(TrainOutcome {
        episodes: summaries,
        memory: memory_path,
        steps_per_second: total_steps as f64 / busy.as_secs_f64().max(1e-9),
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
