//! Training one stage: `marta train`'s request, and the inproc trainer (lockstep with
//! direct calls between the codelets) beside the launcher's transports.

use crate::hosting::agent::{
    TrainOutcome, Transport, inproc_agent, rate, start_memory, world_seed,
};
use crate::hosting::record::RunRecorder;
use crate::store::InputError;
use crate::store::config::StageConfig;
use crate::store::run::{RunDir, checkpoint_path, memory_path};
use anyhow::Result;
use marta_cognition::Mode;
use marta_runtime::EpisodeSummary;
use marta_runtime::node::StepSink;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// One `marta train`, as the command line and Python ask for it.
#[derive(Debug, Clone)]
pub struct TrainRequest {
    /// The stage file.
    pub config: PathBuf,
    /// Its `--set` overrides.
    pub set: Vec<crate::store::config::Override>,
    /// The run seed, when not the file's.
    pub seed: Option<u64>,
    /// Episodes, when not the file's.
    pub episodes: Option<u32>,
    /// The memory to start from.
    pub from: Option<PathBuf>,
    /// The run folder.
    pub out: PathBuf,
    /// How the codelets talk.
    pub transport: Transport,
    /// Continue a stopped run in `out`.
    pub resume: bool,
    /// Replace a run in `out`, keeping the old one aside.
    pub force: bool,
}

impl TrainRequest {
    /// Loads the stage file with the overrides, checks it, claims the folder and
    /// trains.
    pub fn run(&self) -> Result<(StageConfig, TrainOutcome)> {
        let mut cfg = StageConfig::load_with(&self.config, &self.set)?;
        cfg.training.seed = self.seed.unwrap_or(cfg.training.seed);
        cfg.training.episodes = self.episodes.unwrap_or(cfg.training.episodes);
        cfg.validate()
            .map_err(|e| InputError(format!("{}: {e}", self.config.display())))?;
        let _lock = if self.force {
            Some(crate::store::folder::claim(
                &self.out,
                crate::store::folder::Reuse::Force,
            )?)
        } else {
            None
        };
        let o = run_on(
            &cfg,
            &self.out,
            self.from.as_deref(),
            self.transport,
            self.resume,
        )?;
        Ok((cfg, o))
    }
}

/// Trains `cfg`'s stage into `out`, starting from `from` (a memory file) or from
/// scratch.
pub fn run(cfg: &StageConfig, out: &Path, from: Option<&Path>) -> Result<TrainOutcome> {
    run_resumable(cfg, out, from, false)
}

/// Trains `cfg`'s stage into `out` in one process; with `resume`, continues a run that
/// was stopped, from its checkpoint. The result is the same as an uninterrupted run.
pub fn run_resumable(
    cfg: &StageConfig,
    out: &Path,
    from: Option<&Path>,
    resume: bool,
) -> Result<TrainOutcome> {
    let mut dir = RunDir::open(cfg, out, from, resume)?;
    let cfg = &dir.config(cfg);
    let memory = start_memory(cfg, dir.start_memory.as_deref())?;
    let mut agent = inproc_agent(cfg, memory, Mode::Train)?;
    let episodes = cfg.training.episodes;
    let (mut busy, mut total_steps) = (Duration::ZERO, 0u64);
    let progress = crate::store::progress::bar(cfg.stage, episodes, dir.done.len() as u32);
    let mut recorder = RunRecorder::new(cfg, out, dir.start_memory.clone(), "inproc")?;
    crate::store::interrupt::catch();
    for episode in dir.done.len() as u32 + 1..=episodes {
        if crate::store::interrupt::requested() {
            progress.abandon();
            dir.sync()?;
            recorder.close()?;
            return Err(crate::store::Interrupted(format!(
                "interrupted before episode {episode}; {} episodes are in {}",
                episode - 1,
                out.display()
            ))
            .into());
        }
        let t = Instant::now();
        let mut failed = None;
        let s = agent.run_episode(episode, world_seed(cfg, episode), |log, f, sal| {
            if failed.is_none() {
                failed = recorder.step(log, f, sal).err();
            }
        })?;
        if let Some(e) = failed {
            anyhow::bail!(e);
        }
        busy += t.elapsed();
        total_steps += u64::from(s.steps);
        let memory = agent.mind.cognition.cognition().memory();
        memory.save(&checkpoint_path(out, episode))?;
        dir.finish_episode(s, memory.len())?;
        crate::store::progress::advance(&progress, &s, rate(total_steps, busy));
    }
    progress.finish_and_clear();
    dir.sync()?;
    recorder.close()?;
    let memory_path = memory_path(out, cfg.stage);
    agent
        .mind
        .cognition
        .cognition()
        .memory()
        .save(&memory_path)?;
    Ok(TrainOutcome {
        episodes: dir.done,
        memory: memory_path,
        steps_per_second: rate(total_steps, busy),
        restarts: 0,
    })
}

/// One line about a finished run: the means of its last 20 episodes and its speed.
pub fn describe(stage: marta_vocab::Stage, o: &TrainOutcome) -> String {
    let last: Vec<_> = o.episodes.iter().rev().take(20).collect();
    let mean = |f: &dyn Fn(&EpisodeSummary) -> f64| {
        last.iter().map(|s| f(s)).sum::<f64>() / last.len().max(1) as f64
    };
    format!(
        "stage {stage}: {} episodes, last {} mean reward {:.1}, mean steps {:.1}; {:.0} steps/s; memory {}",
        o.episodes.len(),
        last.len(),
        mean(&|s| f64::from(s.reward)),
        mean(&|s| f64::from(s.steps)),
        o.steps_per_second,
        o.memory.display()
    )
}

/// Trains on `transport`; with `resume`, continues a stopped run.
pub fn run_on(
    cfg: &StageConfig,
    out: &Path,
    from: Option<&Path>,
    transport: Transport,
    resume: bool,
) -> Result<TrainOutcome> {
    match transport {
        Transport::Inproc => run_resumable(cfg, out, from, resume),
        t => crate::hosting::launcher::run_resumable(cfg, out, from, t, None, resume),
    }
}
