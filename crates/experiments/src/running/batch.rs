//! Many training runs in one process: each run keeps its own attention, cognition,
//! folder and recorder, and the worlds of all runs are stepped together by one
//! [`WorldBatch`] (physics over the cores, every frame in one render submission).
//! Each run's files are the bytes its run alone gives: the worlds are independent and
//! every run's steps keep their lockstep order.

use crate::hosting::agent::{TrainOutcome, rate, start_memory, world_seed};
use crate::hosting::episodes::{Checkpoint, EpisodeLoop};
use crate::hosting::record::RunRecorder;
use crate::running::curriculum::{Arm, ChildRun, CurriculumConfig, Part, Plan, StageResult};
use crate::store::InputError;
use crate::store::config::StageConfig;
use crate::store::write_atomic;
use crate::store::{AppError, Context, Result};
use marta_attention::codelet::AttentionCodelet;
use marta_cognition::codelet::CognitionCodelet;
use marta_cognition::{Cognition, Mode};
use marta_runtime::Mind;
use marta_sim::{WorldBatch, WorldIo};
use marta_vocab::Stage;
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
    mind: Mind<AttentionCodelet, CognitionCodelet>,
    episode: Option<u32>,
}

impl Lane {
    fn open(run: &BatchRun) -> Result<Self> {
        let episodes =
            EpisodeLoop::open(&run.cfg, &run.out, run.from.as_deref(), run.resume, false)?;
        let cfg = episodes.config();
        let memory = start_memory(cfg, episodes.dir.start_memory.as_deref())?;
        let attention = AttentionCodelet::new(&cfg.attention)?;
        let cognition = Cognition::new(&cfg.cognition, cfg.stage, memory, Mode::Train)?;
        let cognition = CognitionCodelet::new(cognition, cfg.training.episodes, cfg.training.seed);
        let recorder =
            RunRecorder::new(cfg, &run.out, episodes.dir.start_memory.clone(), "inproc")?;
        let mind = Mind::new(attention, cognition, cfg.cognition.goal_distance);
        let mut lane = Self {
            out: run.out.clone(),
            run: episodes,
            recorder,
            mind,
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
            self.mind.begin(k, world_seed(self.run.config(), k));
        }
    }

    /// After the sim: one agent step; at an episode's end, its checkpoint and row.
    fn think(&mut self) -> Result<()> {
        let mut failed = None;
        let recorder = &mut self.recorder;
        let ended = self.mind.think(|log, f, sal| {
            if failed.is_none() {
                failed = recorder.take(log, f, sal).err();
            }
        })?;
        if let Some(e) = failed {
            return Err(e);
        }
        let Some(s) = ended else {
            return Ok(());
        };
        let memory = self.mind.cognition.codelet.cognition().memory();
        self.run
            .finish(s, Checkpoint::Write(memory), Duration::ZERO)?;
        self.next_episode();
        Ok(())
    }

    /// Closes the folder and the recorder; the outcome when every episode is done,
    /// its speed over the batch's wall time.
    fn close(mut self, seconds: f64) -> Result<Option<TrainOutcome>> {
        self.recorder.close()?;
        let steps = self.run.steps();
        let memory = self.mind.cognition.codelet.cognition().memory();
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
            AppError::from(InputError(e.to_string()))
        }
        e => AppError::from(e),
    }
}

/// Trains every run on one batch of at most `width` worlds stepped together; when a
/// run ends, the next one takes its world, so no run waits for the slowest of a
/// batch. Every run must have the same camera. Returns each run's outcome, in order.
pub fn train(runs: &[BatchRun], width: usize) -> Result<Vec<TrainOutcome>> {
    let width = width.clamp(1, runs.len().max(1));
    let mut lanes = runs
        .iter()
        .take(width)
        .enumerate()
        .map(|(k, r)| Open::new(k, r).map(Some))
        .collect::<Result<Vec<_>>>()?;
    // The lanes' configs are pinned to the renderers their folders store.
    let mut worlds = world_batch(lanes.iter().flatten().map(|o| o.lane.run.config()))?;
    let total: u32 = runs.iter().map(|r| r.cfg.training.episodes).sum();
    let progress = crate::store::progress::bar(runs[0].cfg.stage, total, 0);
    let mut queue = Queue {
        outcomes: runs.iter().map(|_| None).collect(),
        next: lanes.len(),
        closed_episodes: 0,
        stopped: Vec::new(),
    };
    crate::store::interrupt::catch();
    loop {
        queue.refill(&mut lanes, &mut worlds, runs)?;
        if lanes.iter().all(Option::is_none) {
            break;
        }
        let mut io: Vec<Option<WorldIo<'_>>> = lanes
            .iter_mut()
            .map(|o| {
                o.as_mut()
                    .filter(|o| o.lane.running())
                    .map(|o| o.lane.mind.sim_io())
            })
            .collect();
        worlds.process(&mut io)?;
        drop(io);
        think_all(&mut lanes)?;
        let open: usize = lanes
            .iter()
            .flatten()
            .map(|o| o.lane.run.dir.done.len())
            .sum();
        progress.set_position((queue.closed_episodes + open) as u64);
    }
    progress.finish_and_clear();
    queue.finish(runs)
}

/// The runs of a batch beyond its worlds, and what the finished ones gave.
struct Queue {
    outcomes: Vec<Option<TrainOutcome>>,
    /// The first run not yet given a world.
    next: usize,
    /// Episodes done by the runs closed so far.
    closed_episodes: usize,
    /// The folders of runs stopped before their last episode.
    stopped: Vec<String>,
}

impl Queue {
    /// Closes every lane whose run has ended and gives its world to the next run (a
    /// run with nothing left to train closes at once and the next one is tried), unless
    /// a stop was asked for or a run stopped early: then nothing new starts.
    fn refill(
        &mut self,
        lanes: &mut [Option<Open>],
        worlds: &mut WorldBatch,
        runs: &[BatchRun],
    ) -> Result<()> {
        for (slot, lane) in lanes.iter_mut().enumerate() {
            while let Some(done) = lane.take_if(|o| !o.lane.running()) {
                self.close(done)?;
                let stopping = !self.stopped.is_empty() || crate::store::interrupt::requested();
                if self.next >= runs.len() || stopping {
                    break;
                }
                let next = Open::new(self.next, &runs[self.next])?;
                self.next += 1;
                worlds
                    .replace(slot, &next.lane.run.config().sim())
                    .map_err(batch_error)?;
                *lane = Some(next);
            }
        }
        Ok(())
    }

    /// Closes a lane whose run has ended: its outcome, or its folder among the stopped.
    fn close(&mut self, done: Open) -> Result<()> {
        self.closed_episodes += done.lane.run.dir.done.len();
        let (k, out) = (done.index, done.lane.out.clone());
        match done.close()? {
            Some(o) => self.outcomes[k] = Some(o),
            None => self.stopped.push(out.display().to_string()),
        }
        Ok(())
    }

    /// Every run's outcome, in order; interrupted when a run stopped early or never
    /// started.
    fn finish(mut self, runs: &[BatchRun]) -> Result<Vec<TrainOutcome>> {
        if !self.stopped.is_empty() || self.next < runs.len() {
            let unstarted = runs[self.next..]
                .iter()
                .map(|r| r.out.display().to_string());
            self.stopped.extend(unstarted);
            return Err(AppError::Interrupted(format!(
                "interrupted between episodes; {} can be resumed",
                self.stopped.join(", ")
            )));
        }
        self.outcomes
            .into_iter()
            .map(|o| o.ok_or_else(|| AppError::failed("a run of the batch did not finish")))
            .collect()
    }
}

/// A run that holds a world of the batch: its place in the runs, its lane and when it
/// began.
struct Open {
    index: usize,
    lane: Lane,
    began: Instant,
}

impl Open {
    fn new(index: usize, run: &BatchRun) -> Result<Self> {
        Ok(Self {
            index,
            lane: Lane::open(run)?,
            began: Instant::now(),
        })
    }

    /// The lane closed, its speed over its own wall time.
    fn close(self) -> Result<Option<TrainOutcome>> {
        self.lane.close(self.began.elapsed().as_secs_f64())
    }
}

/// One agent step of every running lane, the lanes split over the cores.
fn think_all(lanes: &mut [Option<Open>]) -> Result<()> {
    each_mut(lanes, |o| {
        if let Some(l) = o.as_mut().map(|o| &mut o.lane).filter(|l| l.running()) {
            l.think()
                .with_context(|| format!("the run in {}", l.out.display()))?;
        }
        Ok(())
    })
    .map(drop)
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

/// One stage job of one curriculum, ready to train in a batch.
struct StageRun {
    cfg: StageConfig,
    dir: PathBuf,
    from: Option<PathBuf>,
    arm: Arm,
}

/// Trains every job (those done already are kept), the jobs of one camera through
/// `width` worlds; the results in the jobs' order.
fn train_stages(jobs: Vec<StageRun>, resume: bool, width: usize) -> Result<Vec<StageResult>> {
    let mut results: Vec<Option<StageResult>> = Vec::with_capacity(jobs.len());
    let mut pending = Vec::new();
    for (k, j) in jobs.iter().enumerate() {
        let done = crate::running::curriculum::completed(
            &j.cfg,
            &j.dir,
            j.from.as_deref(),
            j.arm,
            resume,
        )?;
        if done.is_none() {
            pending.push(k);
        }
        results.push(done);
    }
    // Runs of one camera share a batch.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for k in pending {
        let same = |g: &Vec<usize>| {
            let a = &jobs[g[0]].cfg;
            a.camera == jobs[k].cfg.camera && a.render == jobs[k].cfg.render
        };
        match groups.iter_mut().find(|g| same(g)) {
            Some(g) => g.push(k),
            None => groups.push(vec![k]),
        }
    }
    for group in groups {
        let runs: Vec<BatchRun> = group
            .iter()
            .map(|&k| BatchRun {
                cfg: jobs[k].cfg.clone(),
                out: jobs[k].dir.clone(),
                from: jobs[k].from.clone(),
                resume: resume && jobs[k].dir.join("config.toml").exists(),
            })
            .collect();
        let t = Instant::now();
        let outcomes = train(&runs, width)?;
        let seconds = t.elapsed().as_secs_f64();
        for (&k, outcome) in group.iter().zip(outcomes) {
            results[k] = Some(StageResult {
                arm: jobs[k].arm,
                stage: jobs[k].cfg.stage,
                outcome,
                dir: jobs[k].dir.clone(),
                seconds,
            });
        }
    }
    results
        .into_iter()
        .map(|r| r.ok_or_else(|| AppError::failed("a stage of the batch was not trained")))
        .collect()
}

/// One curriculum of a batch: its config and stage files, as the child run it
/// stands for loads them.
fn load_curriculum(run: &ChildRun) -> Result<(CurriculumConfig, [StageConfig; 3])> {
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

/// Trains whole curricula (each one as its child run would, into its own folder: the
/// stage folders), the curricula dealt out to one batch per core, each batch on its
/// own thread with its own worlds and renderer (see [`train_batch`]). What a finished
/// folder gets besides (summary, figures, claims) is the caller's.
pub fn train_curricula(runs: &[ChildRun], width: usize) -> Result<Trained> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let parts = cores.min(runs.len()).max(1);
    if parts == 1 {
        return train_batch(runs, width);
    }
    let started = Instant::now();
    // Dealt round-robin, so that a variant's seeds (often alike in cost) spread out.
    let hands: Vec<Vec<ChildRun>> = (0..parts)
        .map(|p| runs.iter().skip(p).step_by(parts).cloned().collect())
        .collect();
    let trained = std::thread::scope(|s| {
        let handles: Vec<_> = hands
            .iter()
            .map(|hand| s.spawn(move || train_batch(hand, width)))
            .collect();
        let results: Vec<Result<Trained>> = handles
            .into_iter()
            .map(|h| {
                h.join()
                    .map_err(|_| AppError::failed("a batch's thread panicked"))?
            })
            .collect();
        every_batch(results)
    })?;
    // Back in the order of `runs`: run k is hand k % parts, place k / parts.
    let mut hands: Vec<_> = trained
        .into_iter()
        .map(|t| (t.runs.into_iter(), t.locks.into_iter()))
        .collect();
    let (mut out, mut locks) = (Vec::with_capacity(runs.len()), Vec::new());
    for k in 0..runs.len() {
        let (rs, ls) = &mut hands[k % parts];
        out.extend(rs.next());
        locks.extend(ls.next());
    }
    Ok(Trained {
        runs: out,
        locks,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Every batch's result, once all have ended: a failure before any stop, and the
/// stops of all batches in one message, so that every resumable folder is named.
fn every_batch(results: Vec<Result<Trained>>) -> Result<Vec<Trained>> {
    let (mut done, mut stops) = (Vec::new(), Vec::new());
    for r in results {
        match r {
            Ok(t) => done.push(t),
            Err(AppError::Interrupted(what)) => stops.push(what),
            Err(e) => return Err(e),
        }
    }
    if stops.is_empty() {
        Ok(done)
    } else {
        Err(AppError::Interrupted(stops.join("; ")))
    }
}

/// Trains whole curricula in one batch, every stage of every curriculum through up to
/// `width` worlds: stage 1 of all, then stage 2 of both arms of all, then stage 3.
fn train_batch(runs: &[ChildRun], width: usize) -> Result<Trained> {
    let started = Instant::now();
    let mut items = Vec::with_capacity(runs.len());
    let mut locks = Vec::with_capacity(runs.len());
    for run in runs {
        let (cfg, stages) = load_curriculum(run)?;
        let resume = run.started();
        locks.push(crate::store::folder::claim(
            &cfg.out,
            crate::store::folder::Reuse::from_flags(resume, false),
        )?);
        write_atomic(
            &cfg.out.join("curriculum.toml"),
            toml::to_string_pretty(&cfg)?.as_bytes(),
        )?;
        items.push((cfg, stages, resume));
    }
    let resume = runs.iter().any(ChildRun::started);
    // Every curriculum's plan, run wave by wave: stage 1 of all, then what waits for
    // it, and so on.
    let plans: Vec<Plan> = items
        .iter()
        .map(|(c, _, _)| Plan::new(c.scratch, Part::All))
        .collect();
    let mut results: Vec<Vec<Option<StageResult>>> = plans
        .iter()
        .map(|p| p.jobs.iter().map(|_| None).collect())
        .collect();
    let waves = plans.iter().map(|p| p.waves().len()).max().unwrap_or(0);
    for wave in 0..waves {
        let mut jobs = Vec::new();
        let mut owner = Vec::new();
        for (i, (c, s, _)) in items.iter().enumerate() {
            for &k in plans[i].waves().get(wave).into_iter().flatten() {
                let job = plans[i].jobs[k];
                let from = match job.after {
                    Some(a) if job.reuses => {
                        results[i][a].as_ref().map(|r| r.outcome.memory.clone())
                    }
                    _ => None,
                };
                let mut cfg = s[usize::from(job.stage.number()) - 1].clone();
                if job.stage != Stage::One {
                    // Every stage renders on stage 1's backend.
                    crate::store::run::pin_to_stored(
                        &mut cfg,
                        &c.out.join(Arm::Both.dir(Stage::One)),
                    )?;
                }
                jobs.push(StageRun {
                    cfg,
                    dir: c.out.join(job.arm.dir(job.stage)),
                    from,
                    arm: job.arm,
                });
                owner.push((i, k));
            }
        }
        for ((i, k), r) in owner.into_iter().zip(train_stages(jobs, resume, width)?) {
            results[i][k] = Some(r);
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let runs = items
        .into_iter()
        .zip(results)
        .map(|((cfg, _, _), rs)| {
            let mut rs: Vec<StageResult> = rs.into_iter().flatten().collect();
            // The summary lists stage 1, then the reuse arm, then the scratch arm.
            rs.sort_by_key(|r| (r.arm, r.stage));
            (cfg, rs)
        })
        .collect();
    Ok(Trained {
        runs,
        locks,
        seconds,
    })
}
