//! The board of a batched training: every run is a job, waiting for the job before it
//! or ready or under way or done. A worker per core (each on its own thread) takes
//! the first ready job whenever one has a world free, and each steps its runs in
//! batches, one [`WorldBatch`] per camera setting, so runs of different stages train side by
//! side and no world waits for the slowest run of a wave.

use super::{BatchRun, Lane, batch_error};
use crate::hosting::agent::TrainOutcome;
use crate::running::curriculum::{Arm, CurriculumConfig, StageJob, completed};
use crate::store::config::StageConfig;
use crate::store::{AppError, Context, Result};
use indicatif::ProgressBar;
use marta_sim::{SimConfig, WorldBatch, WorldIo};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// What a curriculum's stage job knows of its curriculum.
#[derive(Clone)]
struct StageOf {
    /// Its arm.
    arm: Arm,
    /// The stage's name.
    name: String,
    /// The curriculum's first stage folder, whose renderer every later stage takes;
    /// `None` for that stage itself.
    first: Option<PathBuf>,
}

/// One run to train, and what it waits for.
pub(super) struct Job {
    run: BatchRun,
    /// The job that must finish first, and whether this one starts from its memory.
    after: Option<(usize, bool)>,
    /// A curriculum's stage. Once the job it waits for is done, it renders on the
    /// first stage's renderer and, when its folder already holds the whole stage, it
    /// is done without training.
    stage: Option<StageOf>,
    /// How many jobs come before it in its chain: ready jobs start shallowest first,
    /// so the last jobs to end are many short ones side by side, not one long chain.
    depth: usize,
}

impl Job {
    /// A run that waits for nothing.
    pub(super) fn run(run: BatchRun) -> Self {
        Self {
            run,
            after: None,
            stage: None,
            depth: 0,
        }
    }

    /// Stage job `job` of the curriculum `cur`, whose jobs begin at `base` on the
    /// board; `depth` is its place in its chain.
    pub(super) fn stage(
        cfg: StageConfig,
        cur: &CurriculumConfig,
        job: StageJob,
        (base, depth): (usize, usize),
    ) -> Self {
        let entry = &cur.stages[job.stage];
        let first = cur.first_dir().map(|d| cur.out.join(d));
        let dir = cur.out.join(entry.dir(job.arm));
        Self {
            run: BatchRun {
                cfg,
                out: dir.clone(),
                from: None,
                resume: false,
            },
            after: job.after.map(|a| (base + a, job.reuses)),
            stage: Some(StageOf {
                arm: job.arm,
                name: entry.name.clone(),
                first: first.filter(|f| *f != dir),
            }),
            depth,
        }
    }
}

/// Where a job stands.
enum State {
    Waiting,
    /// Its wait is over; a worker prepares it (outside the lock).
    Preparing,
    Ready,
    Running,
    /// Stopped by Ctrl-C before its last episode.
    Stopped,
    /// Its outcome and wall time.
    Done(TrainOutcome, f64),
}

/// A job whose wait is over, to be prepared outside the board's lock.
struct Unblocked {
    job: usize,
    run: BatchRun,
    stage: Option<StageOf>,
}

/// What preparing a job found: it is ready to train, or done already.
enum Prepared {
    Ready(Box<BatchRun>),
    Done(TrainOutcome, f64),
}

impl Unblocked {
    /// Pins a stage to the first stage's renderer and finds it done when its folder
    /// already holds the whole stage (a continued curriculum).
    fn prepare(mut self, resume: bool) -> Result<(usize, Prepared)> {
        if let Some(of) = &self.stage {
            let run = &mut self.run;
            if let Some(first) = &of.first {
                // Every stage renders on the first stage's backend.
                crate::store::run::pin_to_stored(&mut run.cfg, first)?;
            }
            let from = run.from.as_deref();
            if let Some(r) = completed(&run.cfg, &of.name, &run.out, from, of.arm, resume)? {
                return Ok((self.job, Prepared::Done(r.outcome, r.seconds)));
            }
            run.resume = resume && run.out.join("config.toml").exists();
        }
        Ok((self.job, Prepared::Ready(Box::new(self.run))))
    }
}

/// The jobs and their states, shared by the workers under one lock.
struct Board {
    jobs: Vec<Job>,
    states: Vec<State>,
    /// Episodes done, over all jobs.
    progress: ProgressBar,
}

impl Board {
    /// The board, and the jobs that wait for nothing.
    fn new(jobs: Vec<Job>, progress: ProgressBar) -> (Self, Vec<Unblocked>) {
        let mut board = Self {
            states: jobs.iter().map(|_| State::Waiting).collect(),
            jobs,
            progress,
        };
        let free = (0..board.jobs.len())
            .filter(|&k| board.jobs[k].after.is_none())
            .collect::<Vec<_>>();
        let todo = free.into_iter().map(|k| board.unblock(k)).collect();
        (board, todo)
    }

    /// Job k's wait is over: it starts from the memory of the job it follows when it
    /// reuses it.
    fn unblock(&mut self, k: usize) -> Unblocked {
        let job = &mut self.jobs[k];
        if let Some((a, true)) = job.after
            && let State::Done(o, _) = &self.states[a]
        {
            job.run.from = Some(o.memory.clone());
        }
        self.states[k] = State::Preparing;
        Unblocked {
            job: k,
            run: job.run.clone(),
            stage: job.stage.clone(),
        }
    }

    /// Job k, prepared: ready, or done (and the jobs that wait for it unblocked).
    fn settle(&mut self, k: usize, prepared: Prepared) -> Vec<Unblocked> {
        match prepared {
            Prepared::Ready(run) => {
                self.jobs[k].run = *run;
                self.states[k] = State::Ready;
                Vec::new()
            }
            Prepared::Done(o, seconds) => {
                self.progress.inc(o.episodes.len() as u64);
                self.finish(k, Some(o), seconds)
            }
        }
    }

    /// Job k ended: done with its outcome (the jobs that wait for it are unblocked),
    /// or stopped early.
    fn finish(&mut self, k: usize, outcome: Option<TrainOutcome>, seconds: f64) -> Vec<Unblocked> {
        let Some(o) = outcome else {
            self.states[k] = State::Stopped;
            return Vec::new();
        };
        self.states[k] = State::Done(o, seconds);
        let next: Vec<usize> = (0..self.jobs.len())
            .filter(|&j| self.jobs[j].after.is_some_and(|(a, _)| a == k))
            .collect();
        next.into_iter().map(|j| self.unblock(j)).collect()
    }

    /// Whether no new job may start: a stopped run or Ctrl-C.
    fn stopping(&self) -> bool {
        crate::store::interrupt::requested()
            || self.states.iter().any(|s| matches!(s, State::Stopped))
    }

    /// The shallowest ready job (the first of those), now under way.
    fn take(&mut self) -> Option<(usize, BatchRun)> {
        if self.stopping() {
            return None;
        }
        let k = (0..self.jobs.len())
            .filter(|&k| matches!(self.states[k], State::Ready))
            .min_by_key(|&k| (self.jobs[k].depth, k))?;
        self.states[k] = State::Running;
        Some((k, self.jobs[k].run.clone()))
    }

    /// Whether a worker with nothing under way is done: no job will become ready for
    /// it (none is ready or being prepared, and none runs that another waits for), or
    /// a stop was asked for.
    fn over(&self) -> bool {
        let any = |f: fn(&State) -> bool| self.states.iter().any(f);
        self.stopping()
            || !(any(|s| matches!(s, State::Ready | State::Preparing))
                || (any(|s| matches!(s, State::Running)) && any(|s| matches!(s, State::Waiting))))
    }

    /// Every job's outcome and wall time, in order; interrupted when a run stopped
    /// early or a ready one never started.
    fn results(self) -> Result<Vec<(TrainOutcome, f64)>> {
        let resumable: Vec<String> = self
            .states
            .iter()
            .zip(&self.jobs)
            .filter(|(s, _)| matches!(s, State::Stopped | State::Ready))
            .map(|(_, j)| j.run.out.display().to_string())
            .collect();
        if !resumable.is_empty() {
            return Err(AppError::Interrupted(format!(
                "interrupted between episodes; {} can be resumed",
                resumable.join(", ")
            )));
        }
        self.states
            .into_iter()
            .map(|s| match s {
                State::Done(o, seconds) => Ok((o, seconds)),
                _ => Err(AppError::failed("a run of the batch did not finish")),
            })
            .collect()
    }
}

/// The board under its lock, the signal that a job ended, the episodes done, whether
/// a continued curriculum is trained, and whether a worker failed.
struct Shared {
    board: Mutex<Board>,
    ended: Condvar,
    progress: ProgressBar,
    resume: bool,
    failed: AtomicBool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Board> {
        // A worker that panicked holding the lock fails the batch through its join.
        self.board.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Whether a worker failed: the others stop at once.
    fn failed(&self) -> bool {
        self.failed.load(Ordering::Relaxed)
    }

    /// A worker failed: every worker stops.
    fn fail(&self) {
        self.failed.store(true, Ordering::Relaxed);
        self.ended.notify_all();
    }

    /// Prepares the unblocked jobs outside the lock and settles each on the board,
    /// with the jobs that their being done already unblocks.
    fn settle(&self, mut todo: Vec<Unblocked>) -> Result<()> {
        while let Some(u) = todo.pop() {
            let (k, prepared) = u.prepare(self.resume)?;
            todo.extend(self.lock().settle(k, prepared));
            self.ended.notify_all();
        }
        Ok(())
    }
}

/// Marks the batch failed when its worker's thread unwinds from a panic, so that no
/// other worker waits for the jobs it held.
struct FailOnPanic<'a>(&'a Shared);

impl Drop for FailOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.fail();
        }
    }
}

/// Trains every job through at most `width` worlds at once, split over a worker per
/// core; every job's outcome and wall time, in order.
pub(super) fn run(jobs: Vec<Job>, width: usize, resume: bool) -> Result<Vec<(TrainOutcome, f64)>> {
    let Some(first) = jobs.first() else {
        return Ok(Vec::new());
    };
    let total: u32 = jobs.iter().map(|j| j.run.cfg.training.episodes).sum();
    let progress = crate::store::progress::bar(first.run.cfg.stage, total, 0);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let width = width.max(1);
    // A worker a core: lavapipe draws a submission on a thread of its own, which fills
    // the core while its worker waits, and the more scenes a submission carries, the
    // less llvmpipe spends a frame.
    let workers = cores.min(width).min(jobs.len()).max(1);
    let (board, todo) = Board::new(jobs, progress.clone());
    let shared = Shared {
        board: Mutex::new(board),
        ended: Condvar::new(),
        progress,
        resume,
        failed: AtomicBool::new(false),
    };
    crate::store::interrupt::catch();
    shared.settle(todo)?;
    let worked: Vec<Result<()>> = std::thread::scope(|s| {
        let shared = &shared;
        let handles: Vec<_> = (0..workers)
            // The worlds dealt out: the first `width % workers` workers get one more.
            .map(|i| width / workers + usize::from(i < width % workers))
            .map(|lanes| s.spawn(move || work(shared, lanes)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .map_err(|_| AppError::failed("a thread of the batch panicked"))?
            })
            .collect()
    });
    shared.progress.finish_and_clear();
    worked.into_iter().collect::<Result<()>>()?;
    shared
        .board
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .results()
}

/// One worker: its runs through up to `lanes` worlds, until the board is over; a
/// failure (an error or a panic) stops the other workers.
fn work(shared: &Shared, lanes: usize) -> Result<()> {
    let _guard = FailOnPanic(shared);
    let mut worker = Worker {
        benches: Vec::new(),
        lanes,
    };
    let r = worker.go(shared);
    if r.is_err() {
        shared.fail();
    }
    r
}

/// A run that holds a world: its job and when it began.
struct Open {
    job: usize,
    lane: Lane,
    began: Instant,
}

/// The worlds of one camera setting and the runs in them.
struct Bench {
    worlds: WorldBatch,
    seats: Vec<Option<Open>>,
}

/// A worker's batches, one per camera setting, and how many runs it may hold.
struct Worker {
    benches: Vec<Bench>,
    lanes: usize,
}

impl Worker {
    fn go(&mut self, shared: &Shared) -> Result<()> {
        loop {
            // Another worker's failure ends the batch at once, as a lone run's failure
            // ends it.
            if shared.failed() {
                return Ok(());
            }
            self.fill(shared)?;
            if self.under_way() == 0 {
                let board = shared.lock();
                if shared.failed() || board.over() {
                    return Ok(());
                }
                // Woken when a job ends elsewhere (the timeout also sees Ctrl-C).
                drop(shared.ended.wait_timeout(board, Duration::from_millis(100)));
                continue;
            }
            for bench in &mut self.benches {
                bench.tick(&shared.progress)?;
            }
            self.close_ended(shared)?;
        }
    }

    /// Runs holding a world.
    fn under_way(&self) -> usize {
        self.benches
            .iter()
            .flat_map(|b| &b.seats)
            .filter(|s| s.is_some())
            .count()
    }

    /// Takes ready jobs while a world is free.
    fn fill(&mut self, shared: &Shared) -> Result<()> {
        while self.under_way() < self.lanes {
            let Some((job, run)) = shared.lock().take() else {
                return Ok(());
            };
            let lane = Lane::open(&run)?;
            shared.progress.inc(lane.run.dir.done.len() as u64);
            self.seat(Open {
                job,
                lane,
                began: Instant::now(),
            })?;
        }
        Ok(())
    }

    /// Gives a run a free world of its camera setting (its config is pinned to the
    /// renderer its folder stores), in a new batch when none has one.
    fn seat(&mut self, open: Open) -> Result<()> {
        let sim: SimConfig = open.lane.run.config().sim();
        let free = self.benches.iter_mut().find_map(|b| {
            let k = b.seats.iter().position(Option::is_none)?;
            b.worlds.accepts(&sim).then_some((b, k))
        });
        match free {
            Some((bench, k)) => {
                bench.worlds.replace(k, &sim).map_err(batch_error)?;
                bench.seats[k] = Some(open);
            }
            None => {
                // One part: the workers already keep the cores busy.
                let worlds =
                    WorldBatch::with_parts(&vec![sim; self.lanes], 1).map_err(batch_error)?;
                let mut seats: Vec<Option<Open>> = (0..self.lanes).map(|_| None).collect();
                seats[0] = Some(open);
                self.benches.push(Bench { worlds, seats });
            }
        }
        Ok(())
    }

    /// Closes every run that has ended and tells the board.
    fn close_ended(&mut self, shared: &Shared) -> Result<()> {
        for seat in self.benches.iter_mut().flat_map(|b| &mut b.seats) {
            let Some(done) = seat.take_if(|o| !o.lane.running()) else {
                continue;
            };
            let seconds = done.began.elapsed().as_secs_f64();
            let outcome = done.lane.close(seconds)?;
            let todo = shared.lock().finish(done.job, outcome, seconds);
            shared.ended.notify_all();
            shared.settle(todo)?;
        }
        Ok(())
    }
}

impl Bench {
    /// One lockstep tick of every running run: the sim of all, then each one's agent.
    fn tick(&mut self, progress: &ProgressBar) -> Result<()> {
        let mut io: Vec<Option<WorldIo<'_>>> = self
            .seats
            .iter_mut()
            .map(|o| {
                o.as_mut()
                    .filter(|o| o.lane.running())
                    .map(|o| o.lane.ring.sim_io())
            })
            .collect();
        if io.iter().all(Option::is_none) {
            return Ok(());
        }
        self.worlds.process(&mut io)?;
        drop(io);
        for lane in self.seats.iter_mut().flatten().map(|o| &mut o.lane) {
            if lane.running()
                && lane
                    .think()
                    .with_context(|| format!("the run in {}", lane.out.display()))?
            {
                progress.inc(1);
            }
        }
        Ok(())
    }
}
