//! Many training runs in one process: each run keeps its own attention, cognition,
//! folder and recorder, and the worlds of the runs under way are stepped together in
//! batches, one [`WorldBatch`] per camera setting (every frame of a batch in one render
//! submission). The runs are jobs on a [`board`]: a job starts as soon as the job it
//! waits for has finished and a world is free, so the stages of different curricula
//! pipeline through the worlds. Each run's files are the bytes its run alone gives:
//! the worlds are independent and every run's steps keep their lockstep order.

mod board;

use board::Job;

use crate::hosting::agent::{TrainOutcome, rate, start_memory, world_seed};
use crate::hosting::episodes::{Checkpoint, EpisodeLoop};
use crate::hosting::record::RunRecorder;
use crate::hosting::registry::{self, Build};
use crate::running::curriculum::{Arm, ChildRun, CurriculumConfig, Part, Plan, StageResult};
use crate::store::config::StageConfig;
use crate::store::write_atomic;
use crate::store::{AppError, Result};
use marta_cognition::Mode;
use marta_runtime::{Actor, Ring};
use marta_sim::WorldBatch;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// One run of a batch: its stage config, folder and start memory, and whether it
/// continues a stopped run.
#[derive(Debug, Clone)]
pub struct BatchRun {
    /// The stage config (its seed, episodes and everything else).
    pub cfg: StageConfig,
    /// The run folder.
    pub out: PathBuf,
    /// The memory file it starts from (none: from scratch).
    pub from: Option<PathBuf>,
    /// Continue the run in `out` from its checkpoint.
    pub resume: bool,
}

/// A run in the batch while it trains.
struct Lane {
    out: PathBuf,
    run: EpisodeLoop,
    recorder: RunRecorder,
    ring: Ring,
    episode: Option<u32>,
}

impl Lane {
    fn open(run: &BatchRun) -> Result<Self> {
        let episodes =
            EpisodeLoop::open(&run.cfg, &run.out, run.from.as_deref(), run.resume, false)?;
        let cfg = episodes.config();
        let memory = start_memory(cfg, episodes.dir.start_memory.as_deref())?;
        let mut build = Build::new(cfg).with_memory(memory, Mode::Train);
        // The batch steps the sims together: each lane's ring is the rest of the graph.
        let mut actors = Actor::codelets(false);
        actors.retain(|a| *a != Actor::Sim);
        let ring = registry::ring(&actors, &mut build)?;
        let recorder =
            RunRecorder::new(cfg, &run.out, episodes.dir.start_memory.clone(), "inproc")?;
        let mut lane = Self {
            out: run.out.clone(),
            run: episodes,
            recorder,
            ring,
            episode: None,
        };
        lane.next_episode();
        Ok(lane)
    }

    /// Whether an episode is under way.
    fn running(&self) -> bool {
        self.episode.is_some()
    }

    /// Begins the next episode, or stops when every episode is done or a stop was
    /// asked for (between episodes, as a lone run stops).
    fn next_episode(&mut self) {
        self.episode = self.run.next().filter(|_| !self.run.stop_requested());
        if let Some(k) = self.episode {
            self.ring.begin(k, world_seed(self.run.config(), k));
        }
    }

    /// After the sim: one agent step; at an episode's end, its checkpoint and row
    /// (and `true`).
    fn think(&mut self) -> Result<bool> {
        let mut failed = None;
        let recorder = &mut self.recorder;
        let ended = self.ring.cycle(|log, f, sal| {
            if failed.is_none() {
                failed = recorder.take(log, f, sal).err();
            }
        })?;
        if let Some(e) = failed {
            return Err(e);
        }
        let Some(s) = ended else {
            return Ok(false);
        };
        let memory = registry::memory(&self.ring)?;
        self.run
            .finish(s, Checkpoint::Write(memory), Duration::ZERO)?;
        self.next_episode();
        Ok(true)
    }

    /// Closes the folder and the recorder; the outcome when every episode is done,
    /// its speed over the batch's wall time.
    fn close(mut self, seconds: f64) -> Result<Option<TrainOutcome>> {
        self.recorder.close()?;
        let steps = self.run.steps();
        let memory = registry::memory(&self.ring)?;
        let outcome = self.run.close(Some(memory), 0)?;
        Ok(outcome.map(|o| TrainOutcome {
            steps_per_second: rate(steps, Duration::from_secs_f64(seconds)),
            ..o
        }))
    }
}

/// The batch of worlds of these stage configs; worlds of several cameras are bad
/// input.
pub(crate) fn world_batch<'a>(cfgs: impl Iterator<Item = &'a StageConfig>) -> Result<WorldBatch> {
    let sims: Vec<_> = cfgs.map(StageConfig::sim).collect();
    WorldBatch::new(&sims).map_err(batch_error)
}

/// Worlds of several cameras, or none, are bad input; the rest fails the run.
fn batch_error(e: marta_sim::BatchError) -> AppError {
    match e {
        e @ (marta_sim::BatchError::MixedCameras { .. } | marta_sim::BatchError::Empty) => {
            AppError::bad_input(e)
        }
        e => AppError::from(e),
    }
}

/// Trains every run through at most `width` worlds at once, split over a worker per
/// core (each on its own thread, with a batch per camera setting); when a run ends,
/// the next one takes its world, so no run waits for the slowest. Returns each run's
/// outcome, in order.
pub fn train(runs: &[BatchRun], width: usize) -> Result<Vec<TrainOutcome>> {
    let jobs = runs.iter().cloned().map(Job::run).collect();
    let done = board::run(jobs, width, false)?;
    Ok(done.into_iter().map(|(o, _)| o).collect())
}

/// Trains whole curricula (each one as its child run would, into its own folder: the
/// stage folders) through at most `width` worlds at once, split over a worker per
/// core: every stage is a job that starts once the stage it follows is done, so the
/// stages of different curricula train together. What a finished folder gets besides
/// (summary, figures, claims) is the caller's.
pub fn train_curricula(runs: &[ChildRun], width: usize) -> Result<Trained> {
    let started = Instant::now();
    let (mut items, mut locks) = (Vec::with_capacity(runs.len()), Vec::new());
    for run in runs {
        let (cfg, stages) = load_curriculum(run)?;
        locks.push(crate::store::folder::claim(
            &cfg.out,
            crate::store::folder::Reuse::from_flags(run.started(), false),
        )?);
        write_atomic(
            &cfg.out.join("curriculum.toml"),
            toml::to_string_pretty(&cfg)?.as_bytes(),
        )?;
        items.push((cfg, stages));
    }
    let resume = runs.iter().any(ChildRun::started);
    let (jobs, owner) = curriculum_jobs(&items);
    let done = board::run(jobs, width, resume)?;
    let mut results: Vec<Vec<StageResult>> = items.iter().map(|_| Vec::new()).collect();
    for ((i, arm, stage, dir), (outcome, seconds)) in owner.into_iter().zip(done) {
        // The jobs are in plan order: the shared stages, then the reuse arm, then the
        // scratch arm, as the summary lists them.
        results[i].push(StageResult {
            arm,
            stage,
            outcome,
            dir,
            seconds,
        });
    }
    let runs = items
        .into_iter()
        .zip(results)
        .map(|((cfg, _), rs)| (cfg, rs))
        .collect();
    Ok(Trained {
        runs,
        locks,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Where a stage job's result goes: its curriculum, arm, stage name and folder.
type Owner = (usize, Arm, String, PathBuf);

/// Every curriculum's stage jobs in plan order, the curricula one after another, and
/// where each one's result goes.
fn curriculum_jobs(items: &[(CurriculumConfig, Vec<StageConfig>)]) -> (Vec<Job>, Vec<Owner>) {
    let (mut jobs, mut owner) = (Vec::new(), Vec::new());
    for (i, (cfg, stages)) in items.iter().enumerate() {
        let plan = Plan::new(&cfg.stages, cfg.scratch, Part::All);
        let base = jobs.len();
        let mut depth = vec![0usize; plan.jobs.len()];
        for (k, job) in plan.jobs.iter().enumerate() {
            depth[k] = job.after.map_or(0, |a| depth[a] + 1);
            let entry = &cfg.stages[job.stage];
            let dir = cfg.out.join(entry.dir(job.arm));
            owner.push((i, job.arm, entry.name.clone(), dir));
            let stage = stages[job.stage].clone();
            jobs.push(Job::stage(stage, cfg, *job, (base, depth[k])));
        }
    }
    (jobs, owner)
}

/// `f` on every item, the items split over the cores; the results in order.
pub fn each_mut<T: Send, R: Send>(
    items: &mut [T],
    f: impl Fn(&mut T) -> Result<R> + Sync,
) -> Result<Vec<R>> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores < 2 || items.len() < 2 {
        return items.iter_mut().map(f).collect();
    }
    let (f, n, chunk) = (&f, items.len(), items.len().div_ceil(cores));
    std::thread::scope(|s| {
        let handles: Vec<_> = items
            .chunks_mut(chunk)
            .map(|c| s.spawn(move || c.iter_mut().map(f).collect::<Result<Vec<R>>>()))
            .collect();
        let mut out = Vec::with_capacity(n);
        for h in handles {
            let part = h
                .join()
                .map_err(|_| AppError::failed("a thread of the batch panicked"))?;
            out.extend(part?);
        }
        Ok(out)
    })
}

/// One curriculum of a batch: its config and stage files, as the child run it
/// stands for loads them.
fn load_curriculum(run: &ChildRun) -> Result<(CurriculumConfig, Vec<StageConfig>)> {
    let (mut cfg, mut stages) = CurriculumConfig::load(&run.config, &run.overrides)?;
    for s in &mut stages {
        s.training.episodes = run.episodes.unwrap_or(s.training.episodes);
        s.training.seed = run.seed;
    }
    cfg.out = run.out.clone();
    // What ran: lockstep calls in this process.
    cfg.transport = crate::hosting::agent::Transport::Inproc;
    Ok((cfg, stages))
}

/// The curricula of a batch, trained: each one's config and stage results (stage 1,
/// then the reuse arm, then the scratch arm, as its summary lists them), the locks on
/// their folders, and the wall time.
pub struct Trained {
    /// Each curriculum's config and its stages' results.
    pub runs: Vec<(CurriculumConfig, Vec<StageResult>)>,
    /// The folders' locks, held until the folders are finished.
    pub locks: Vec<crate::store::folder::FolderLock>,
    /// The wall time of the training, seconds.
    pub seconds: f64,
}
