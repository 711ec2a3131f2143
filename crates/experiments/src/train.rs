//! Training one stage: the transports, the episode seeds, and the inproc trainer
//! (lockstep with direct calls between the codelets).

use crate::InputError;
use crate::config::StageConfig;
use crate::record::RunRecorder;
use crate::run::{RunDir, checkpoint_path, memory_path};
use anyhow::Result;
use marta_attention::codelet::AttentionCodelet;
use marta_cognition::codelet::CognitionCodelet;
use marta_cognition::memory::ProceduralMemory;
use marta_cognition::{Cognition, Mode};
use marta_runtime::node::StepSink;
use marta_runtime::{EpisodeSummary, Lockstep};
use marta_sim::codelet::SimCodelet;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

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

/// One `marta train`, as the command line and Python ask for it.
#[derive(Debug, Clone)]
pub struct TrainRequest {
    /// The stage file.
    pub config: PathBuf,
    /// Its `--set` overrides.
    pub set: Vec<crate::config::Override>,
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
            Some(crate::folder::claim(
                &self.out,
                crate::folder::Reuse::Force,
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

/// How the codelets talk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// Direct calls in one thread, no IPC.
    Inproc,
    /// One thread per actor, over iceoryx2.
    Threads,
    /// One OS process per actor, over iceoryx2, supervised.
    Processes,
}

impl Transport {
    /// The name the command line and the config files use.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Inproc => "inproc",
            Transport::Threads => "threads",
            Transport::Processes => "processes",
        }
    }
}

impl std::str::FromStr for Transport {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        match s {
            "inproc" => Ok(Transport::Inproc),
            "threads" => Ok(Transport::Threads),
            "processes" => Ok(Transport::Processes),
            _ => Err(InputError(format!(
                "transport `{s}`: use processes, threads or inproc"
            ))),
        }
    }
}

/// The world's seed for `episode` of a run (the agent's is
/// [`marta_cognition::episode_seed`] of the run seed itself).
pub fn world_seed(cfg: &StageConfig, episode: u32) -> u64 {
    marta_cognition::episode_seed(cfg.training.seed ^ 0x5157, cfg.stage, episode)
}

/// The memory a run starts from: a file, or an empty memory of the stage.
pub fn start_memory(cfg: &StageConfig, from: Option<&Path>) -> Result<ProceduralMemory> {
    Ok(match from {
        Some(p) => {
            ProceduralMemory::load_for_stage(p, cfg.stage).map_err(|e| InputError(e.to_string()))?
        }
        None => ProceduralMemory::new(cfg.stage, cfg.stage.actions()),
    })
}

/// The three codelets of a stage, wired for direct calls.
pub type InprocAgent = Lockstep<SimCodelet, AttentionCodelet, CognitionCodelet>;

/// Builds the codelets of `cfg` with `memory`, in `mode`.
pub fn inproc_agent(
    cfg: &StageConfig,
    memory: ProceduralMemory,
    mode: Mode,
) -> Result<InprocAgent> {
    let sim = SimCodelet::new(&cfg.sim())?;
    let attention = AttentionCodelet::new(&cfg.attention)?;
    let cognition = Cognition::new(&cfg.cognition, cfg.stage, memory, mode)?;
    let cognition = CognitionCodelet::new(cognition, cfg.training.episodes, cfg.training.seed);
    Ok(Lockstep::new(
        sim,
        attention,
        cognition,
        cfg.cognition.goal_distance,
    ))
}

/// Steps per second over the time spent in episodes.
pub fn rate(steps: u64, busy: Duration) -> f64 {
    steps as f64 / busy.as_secs_f64().max(1e-9)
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
    let progress = crate::progress::bar(cfg.stage, episodes, dir.done.len() as u32);
    let mut recorder = RunRecorder::new(cfg, out, dir.start_memory.clone(), "inproc")?;
    crate::interrupt::catch();
    for episode in dir.done.len() as u32 + 1..=episodes {
        if crate::interrupt::requested() {
            progress.abandon();
            dir.sync()?;
            recorder.close()?;
            return Err(crate::Interrupted(format!(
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
        crate::progress::advance(&progress, &s, rate(total_steps, busy));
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
        t => crate::launcher::run_resumable(cfg, out, from, t, None, resume),
    }
}
