//! Training one stage: `marta train`'s request, and the inproc trainer (lockstep with
//! direct calls between the codelets) beside the launcher's transports.

use crate::hosting::agent::{TrainOutcome, Transport, inproc_agent, start_memory, world_seed};
use crate::hosting::episodes::{Checkpoint, EpisodeLoop};
use crate::hosting::record::{RecordFlags, RunRecorder};
use crate::hosting::registry;
use crate::store::config::{Override, StageConfig};
use crate::store::profile::Profile;
use crate::store::{AppError, Result};
use marta_cognition::Mode;
use marta_runtime::EpisodeSummary;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One `marta train`, as the command line and Python ask for it.
#[derive(Debug, Clone, clap::Args, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainRequest {
    /// Stage configuration file, e.g. configs/stage1.toml.
    pub config: PathBuf,
    /// Change a key of the stage file, `section.key=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse)]
    #[serde(default)]
    pub set: Vec<Override>,
    /// A profile's overrides, before `--set`: a built-in name (`authors-mechanics`)
    /// or a profile file.
    #[arg(long, value_name = "NAME", value_parser = Profile::parse)]
    #[serde(default)]
    pub profile: Option<Profile>,
    /// Override `training.seed`.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override `training.episodes`.
    #[arg(long)]
    pub episodes: Option<u32>,
    /// Start from this procedural-memory file (a previous stage's) instead of scratch.
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// Run folder.
    #[arg(long, default_value = "runs/train")]
    pub out: PathBuf,
    /// How the actors talk: processes or threads over iceoryx2, or inproc (direct
    /// calls).
    #[arg(long, default_value = "processes")]
    pub transport: Transport,
    /// Continue the run in --out (stopped by Ctrl-C or a crash) from its checkpoint.
    #[arg(long)]
    #[serde(default)]
    pub resume: bool,
    /// Replace what the output folder holds, after moving it to `<folder>.old-<time>`.
    #[arg(long, conflicts_with = "resume")]
    #[serde(default)]
    pub force: bool,
    /// What to record and serve live.
    #[command(flatten)]
    #[serde(default)]
    pub record: RecordFlags,
}

impl TrainRequest {
    /// Loads the stage file with the overrides, checks it, claims the folder and
    /// trains.
    pub fn run(&self) -> Result<(StageConfig, TrainOutcome)> {
        let mut set = Profile::then(self.profile.as_ref(), &self.set);
        set.extend(self.record.overrides()?);
        let mut cfg = StageConfig::load_with(&self.config, &set)?;
        cfg.training.seed = self.seed.unwrap_or(cfg.training.seed);
        cfg.training.episodes = self.episodes.unwrap_or(cfg.training.episodes);
        cfg.validate()
            .map_err(|e| AppError::bad_input_at(self.config.display().to_string(), e))?;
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
    let mut run = EpisodeLoop::open(cfg, out, from, resume, true)?;
    let cfg = &run.config().clone();
    let memory = start_memory(cfg, run.dir.start_memory.as_deref())?;
    let mut agent = inproc_agent(cfg, memory, Mode::Train)?;
    let mut recorder = RunRecorder::new(cfg, out, run.dir.start_memory.clone(), "inproc")?;
    crate::store::interrupt::catch();
    while let Some(episode) = run.next() {
        if run.stop_requested() {
            recorder.close()?;
            return Err(run.interrupted(false));
        }
        let t = Instant::now();
        let mut failed = None;
        let s = agent.run_episode(episode, world_seed(cfg, episode), |log, f, sal| {
            if failed.is_none() {
                failed = recorder.take(log, f, sal).err();
            }
        })?;
        if let Some(e) = failed {
            return Err(e);
        }
        let memory = registry::memory(&agent)?;
        run.finish(s, Checkpoint::Write(memory), t.elapsed())?;
    }
    recorder.close()?;
    let memory = registry::memory(&agent)?;
    run.close(Some(memory), 0)?
        .ok_or_else(|| AppError::Failed(format!("the run in {} ended early", out.display())))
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
