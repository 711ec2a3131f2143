//! The study's scheduler: its jobs (curricula, then validation), run a few at a time
//! in child processes with progress bars, stopped together on Ctrl-C.

use super::{Checked, StudyConfig, plan};
use crate::running::curriculum::ChildRun;
use crate::running::validate::ValidateRequest;
use crate::store::{AppError, IoContext, Result};
use crate::store::{InputError, write_atomic};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus};
use std::time::Duration;

/// One unit of work.
#[derive(Debug, Clone)]
pub enum Job {
    /// A curriculum of one variant and seed.
    Train(ChildRun),
    /// Validation of a finished curriculum.
    Validate {
        /// The curriculum's folder.
        run: PathBuf,
        /// Episodes per experiment.
        episodes: u32,
    },
}

impl Job {
    fn done(&self) -> bool {
        match self {
            Job::Train(r) => r.finished(),
            Job::Validate { run, .. } => run.join("validation.csv").exists(),
        }
    }

    /// Validation waits for its curriculum.
    fn ready(&self) -> bool {
        match self {
            Job::Train(_) => true,
            Job::Validate { run, .. } => run.join("claims.md").exists(),
        }
    }

    /// Starts the job; its log goes to `<out>/logs/`.
    fn spawn(&self, scenarios: &Path, logs: &Path) -> Result<Child> {
        std::fs::create_dir_all(logs).at("cannot create", logs)?;
        let log = logs.join(format!("{}.log", self.label().replace(['/', ' '], "-")));
        let file = std::fs::File::create(&log).at("cannot create", &log)?;
        let to_log = |c: &mut std::process::Command| {
            c.stderr(file);
        };
        match self {
            Job::Train(r) => r.spawn(to_log),
            Job::Validate { run, episodes } => {
                // A validation the study did not finish is replaced.
                let request = ValidateRequest {
                    source: run.clone(),
                    experiment: "all".into(),
                    scenarios: scenarios.to_path_buf(),
                    episodes: Some(*episodes),
                    force: true,
                };
                crate::hosting::child::spawn(&request, |c| {
                    c.stdout(std::process::Stdio::null());
                    to_log(c);
                })
                .about(run, || "cannot start a study process".into())
            }
        }
    }

    /// `train <variant>/seed-<k>` or `validate <variant>/seed-<k>`.
    fn label(&self) -> String {
        let (what, dir) = match self {
            Job::Train(r) => ("train", &r.out),
            Job::Validate { run, .. } => ("validate", run),
        };
        let name = |p: Option<&Path>| {
            p.and_then(Path::file_name)
                .map_or(String::new(), |n| n.to_string_lossy().into_owned())
        };
        format!("{what} {}/{}", name(dir.parent()), name(Some(dir)))
    }
}

/// Variant by variant, in the study file's order: its curricula, then the validation
/// of its first seeds, so that the first variants (the default, the profile) are whole
/// first.
fn jobs(cfg: &StudyConfig, variants: &[Checked], curriculum: &Path) -> Vec<Job> {
    let runs = plan(cfg, variants);
    let mut jobs = Vec::with_capacity(2 * runs.len());
    for v in variants {
        let mine: Vec<_> = runs
            .iter()
            .filter(|r| r.variant == v.variant.name)
            .collect();
        jobs.extend(mine.iter().map(|r| {
            Job::Train(ChildRun {
                config: curriculum.to_path_buf(),
                seed: r.seed,
                out: r.out.clone(),
                episodes: cfg.episodes,
                overrides: r.overrides.clone(),
                transport: Some(cfg.transport),
            })
        }));
        jobs.extend(mine.iter().filter(|r| r.validate).map(|r| Job::Validate {
            run: r.out.clone(),
            episodes: r.validation_episodes,
        }));
    }
    jobs
}

/// Episodes one curriculum folder holds so far.
fn episodes_in(dir: &Path) -> u64 {
    let Ok(cur) = crate::running::curriculum::CurriculumConfig::of_run(dir) else {
        return 0;
    };
    cur.folders()
        .iter()
        .filter_map(|f| std::fs::read_to_string(dir.join(&f.dir).join("metrics.csv")).ok())
        .map(|t| t.lines().count().saturating_sub(1) as u64)
        .sum()
}

/// Episodes written so far under `out` (the progress of every curriculum).
fn episodes_done(variants: &[Checked], cfg: &StudyConfig) -> u64 {
    variants
        .iter()
        .flat_map(|v| cfg.seed_dirs(&v.variant))
        .map(|d| episodes_in(&d))
        .sum()
}

/// A bar in the style of the others, with `template` before the bar.
fn styled(bar: ProgressBar, template: &str) -> ProgressBar {
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{template} [{{bar:30}}] {{pos}}/{{len}} {{msg}}  ETA {{eta}}"
        ))
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Records the study in its folder; a folder holding another study is refused.
pub fn claim_folder(cfg: &StudyConfig, resume: bool) -> Result<crate::store::folder::FolderLock> {
    let lock = crate::store::folder::claim(
        &cfg.out,
        crate::store::folder::Reuse::from_flags(resume, false),
    )?;
    let record = cfg.out.join("study.toml");
    let mine = toml::to_string_pretty(cfg)?;
    match std::fs::read_to_string(&record) {
        Ok(old) if old != mine => Err(AppError::from(InputError(format!(
            "{}: holds a different study; choose another `out`",
            cfg.out.display()
        )))),
        Ok(_) if !resume => Err(AppError::from(InputError(format!(
            "{}: holds this study already; use --resume to continue it",
            cfg.out.display()
        )))),
        _ => Ok(write_atomic(&record, mine.as_bytes())?),
    }?;
    Ok(lock)
}

/// The study's jobs that are not done yet: every curriculum of every variant and
/// seed, and the validation of the first seeds, variant by variant.
pub fn pending(cfg: &StudyConfig, variants: &[Checked], curriculum: &Path) -> Vec<Job> {
    jobs(cfg, variants, curriculum)
        .into_iter()
        .filter(|j| !j.done())
        .collect()
}

/// Runs the `pending` jobs in parallel child processes, a few at a time, with a
/// progress bar for the study and one for each job; a Ctrl-C stops them all.
pub fn run(
    cfg: &StudyConfig,
    variants: &[Checked],
    scenarios: &Path,
    mut pending: Vec<Job>,
) -> Result<()> {
    let per_run = u64::from(cfg.episodes.unwrap_or(200)) * 5;
    let runs: u64 = variants
        .iter()
        .map(|v| u64::from(cfg.seeds_of(&v.variant)))
        .sum();
    let total = per_run * runs;
    let bars = MultiProgress::new();
    let bar = styled(bars.add(ProgressBar::new(total)), "{prefix:>32}");
    bar.set_prefix("study");
    let parallel = if cfg.jobs == 0 {
        std::thread::available_parallelism().map_or(2, |n| n.get())
    } else {
        cfg.jobs
    };
    let mut running: Vec<(Job, Child, ProgressBar)> = Vec::new();
    crate::store::interrupt::catch();
    while !pending.is_empty() || !running.is_empty() {
        if crate::store::interrupt::requested() {
            return stop(running);
        }
        while running.len() < parallel {
            let Some(i) = pending.iter().position(Job::ready) else {
                break;
            };
            let job = pending.remove(i);
            let child = job.spawn(scenarios, &cfg.out.join("logs"))?;
            let len = if matches!(job, Job::Train(_)) {
                per_run
            } else {
                1
            };
            let b = styled(bars.add(ProgressBar::new(len)), "{prefix:>32}");
            b.set_prefix(job.label());
            running.push((job, child, b));
        }
        std::thread::sleep(Duration::from_millis(500));
        for k in (0..running.len()).rev() {
            if let Some(status) = running[k].1.try_wait()? {
                let (job, _, b) = running.remove(k);
                b.finish_and_clear();
                bars.remove(&b);
                if let Err(e) = check(&job, status) {
                    // No job may outlive the study: a resume would race with it.
                    halt(running);
                    return Err(e);
                }
            }
        }
        for (job, _, b) in &running {
            if let Job::Train(r) = job {
                b.set_position(episodes_in(&r.out));
            }
        }
        if running.is_empty() && !pending.is_empty() && !pending.iter().any(Job::ready) {
            return Err(AppError::Failed(
                "the study's validation found no finished curriculum".to_string(),
            ));
        }
        bar.set_position(episodes_done(variants, cfg).min(total));
        bar.set_message(format!(
            "episodes, {} running, {} waiting",
            running.len(),
            pending.len()
        ));
    }
    bar.finish_and_clear();
    Ok(())
}

/// Passes the stop on to the running jobs, waits for them, and reports what was kept.
fn stop(running: Vec<(Job, Child, ProgressBar)>) -> Result<()> {
    halt(running);
    Err(AppError::Interrupted(
        "the study was stopped; every finished episode is kept; run it again with --resume to continue".into(),
    ))
}

/// Sends the running jobs Ctrl-C and waits until every one has ended.
fn halt(running: Vec<(Job, Child, ProgressBar)>) {
    for (_, child, _) in &running {
        if let Ok(pid) = i32::try_from(child.id()) {
            // Gone already is fine: it finished or got the same Ctrl-C.
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(pid),
                nix::sys::signal::Signal::SIGINT,
            );
        }
    }
    for (_, mut child, _) in running {
        let _ = child.wait();
    }
}

fn check(job: &Job, status: ExitStatus) -> Result<()> {
    if status.success() {
        return Ok(());
    }
    if status.code() == Some(130) || status.code().is_none() {
        return Err(AppError::Interrupted(format!(
            "{} was stopped; run the study again with --resume to continue",
            job.label()
        )));
    }
    Err(AppError::Failed(format!(
        "{} failed ({status})",
        job.label()
    )))
}
