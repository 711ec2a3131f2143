//! The stages of a curriculum: the shared stages, then both arms (reuse and from
//! scratch), each stage trained on the curriculum's transport, and the run's summary.

use super::CurriculumConfig;
use super::plan::{Arm, Part, Plan};
use crate::hosting::agent::{TrainOutcome, Transport};
use crate::store::config::StageConfig;
use crate::store::write_atomic;
use crate::store::{AppError, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One trained stage of one arm.
#[derive(Debug)]
pub struct StageResult {
    /// Its arm (a shared stage: both).
    pub arm: Arm,
    /// The stage's name.
    pub stage: String,
    /// What training produced.
    pub outcome: TrainOutcome,
    /// Its folder.
    pub dir: PathBuf,
    /// Wall time, seconds.
    pub seconds: f64,
}

impl StageResult {
    /// Whether this invocation trained and timed it: a stage its folder already held
    /// (see [`completed`]) carries no rate.
    pub fn timed(&self) -> bool {
        !self.outcome.steps_per_second.is_nan()
    }

    /// Mean reward and steps over the last `n` episodes.
    pub fn last_means(&self, n: usize) -> (f64, f64) {
        let last: Vec<_> = self.outcome.episodes.iter().rev().take(n).collect();
        if last.is_empty() {
            // An empty float sum is -0.0, which a summary would print as such.
            return (0.0, 0.0);
        }
        let k = last.len() as f64;
        (
            last.iter().map(|s| f64::from(s.reward)).sum::<f64>() / k,
            last.iter().map(|s| f64::from(s.steps)).sum::<f64>() / k,
        )
    }
}

/// The result of a stage its folder already holds whole (with `resume`), if so.
pub(crate) fn completed(
    cfg: &StageConfig,
    name: &str,
    dir: &Path,
    from: Option<&Path>,
    arm: Arm,
    resume: bool,
) -> Result<Option<StageResult>> {
    let memory = crate::store::run::memory_path(dir, cfg.stage);
    if !(resume && dir.join("config.toml").exists() && memory.exists()) {
        return Ok(None);
    }
    let done = crate::store::run::RunDir::open(cfg, dir, from, true)?.done;
    if done.len() != cfg.training.episodes as usize {
        return Ok(None);
    }
    tracing::info!(stage = name, arm = arm.name(), "already complete");
    let outcome = TrainOutcome {
        episodes: done,
        memory,
        steps_per_second: f64::NAN,
        restarts: 0,
    };
    Ok(Some(StageResult {
        arm,
        stage: name.to_string(),
        outcome,
        dir: dir.to_path_buf(),
        seconds: 0.0,
    }))
}

fn train_stage(
    (cfg, name): (&StageConfig, &str),
    dir: &Path,
    from: Option<&Path>,
    transport: Transport,
    arm: Arm,
    resume: bool,
) -> Result<StageResult> {
    if let Some(r) = completed(cfg, name, dir, from, arm, resume)? {
        return Ok(r);
    }
    let t = Instant::now();
    let resume = resume && dir.join("config.toml").exists();
    let outcome = crate::running::train::run_on(cfg, dir, from, transport, resume)?;
    Ok(StageResult {
        arm,
        stage: name.to_string(),
        outcome,
        dir: dir.to_path_buf(),
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// The jobs of `jobs` (indices in the plan), each in `<out>/<its folder>` on the
/// curriculum's transport: a job that reuses starts from the memory of the job it
/// waits for, which `done` or this chain holds.
fn chain(
    cfg: &CurriculumConfig,
    stages: &[StageConfig],
    plan: &Plan,
    jobs: Vec<usize>,
    done: &[(usize, &StageResult)],
    resume: bool,
) -> Result<Vec<StageResult>> {
    let mut mine: Vec<(usize, StageResult)> = Vec::new();
    for k in jobs {
        let job = plan.jobs[k];
        let from = match job.after {
            Some(a) if job.reuses => done
                .iter()
                .map(|(j, r)| (*j, *r))
                .chain(mine.iter().map(|(j, r)| (*j, r)))
                .find(|(j, _)| *j == a)
                .map(|(_, r)| r.outcome.memory.clone()),
            _ => None,
        };
        let entry = &cfg.stages[job.stage];
        let dir = cfg.out.join(entry.dir(job.arm));
        let stage = (&stages[job.stage], entry.name.as_str());
        let r = train_stage(stage, &dir, from.as_deref(), cfg.transport, job.arm, resume)?;
        mine.push((k, r));
    }
    Ok(mine.into_iter().map(|(_, r)| r).collect())
}

/// Runs the curriculum; returns every stage of both arms and the total wall time.
/// With `resume`, completed stages are kept and a stopped one continues from its
/// checkpoint.
pub fn run(
    cfg: &CurriculumConfig,
    stages: &[StageConfig],
    resume: bool,
) -> Result<(Vec<StageResult>, f64)> {
    run_part(cfg, stages, Part::All, resume)
}

/// Runs `part` of the curriculum (see [`run`]); an arm needs the shared stages in
/// the folder, and only the whole curriculum writes the summary.
pub fn run_part(
    cfg: &CurriculumConfig,
    stages: &[StageConfig],
    part: Part,
    resume: bool,
) -> Result<(Vec<StageResult>, f64)> {
    let started = Instant::now();
    let out = &cfg.out;
    let first_dir = out.join(cfg.first_dir().unwrap_or_default());
    let has_first = first_dir.join("config.toml").exists();
    if resume && !has_first {
        return Err(crate::store::InputError(format!(
            "{}: not a curriculum run to resume",
            out.display()
        ))
        .into());
    }
    if matches!(part, Part::Reuse | Part::Scratch) && !resume {
        return Err(crate::store::InputError(
            "an arm continues a run that holds the shared stages".into(),
        )
        .into());
    }
    let _lock =
        crate::store::folder::claim(out, crate::store::folder::Reuse::from_flags(resume, false))?;
    write_atomic(
        &out.join("curriculum.toml"),
        toml::to_string_pretty(cfg)?.as_bytes(),
    )?;
    let plan = Plan::new(&cfg.stages, cfg.scratch, part);
    let shared = plan.chain(Arm::Both);
    let firsts = chain(cfg, stages, &plan, shared.clone(), &[], resume)?;
    // Every stage renders on the first stage's backend, even when another one
    // appeared since.
    let mut stages = stages.to_vec();
    for (k, s) in stages.iter_mut().enumerate() {
        if k != plan.jobs[0].stage {
            crate::store::run::pin_to_stored(s, &first_dir)?;
        }
    }
    let stages = &stages;
    let done: Vec<(usize, &StageResult)> = shared.iter().copied().zip(&firsts).collect();
    let arm = |a: Arm| chain(cfg, stages, &plan, plan.chain(a), &done, resume);
    let arms = plan.arms();
    let mut rest = Vec::new();
    match arms[..] {
        [a, b] => {
            // The arms are independent after the shared stages; there are two cores.
            let (ra, rb) = std::thread::scope(|s| {
                let h = s.spawn(|| arm(b));
                (arm(a), h.join())
            });
            rest.extend(ra?);
            rest.extend(rb.map_err(|_| AppError::Failed(format!("the {b} arm panicked")))??);
        }
        _ => {
            for a in arms {
                rest.extend(arm(a)?);
            }
        }
    }
    let mut results = firsts;
    results.extend(rest);
    let seconds = started.elapsed().as_secs_f64();
    if part == Part::All {
        write_atomic(
            &out.join("summary.md"),
            summary(&results, seconds)?.as_bytes(),
        )?;
    }
    Ok((results, seconds))
}

/// A curriculum's time along its longest chain of stages: stage 1, then the slower
/// arm's stages one after another, as a lone curriculum trains its two arms side by
/// side. A batched study times each curriculum so, not by the batch's wall time.
pub fn chain_seconds(results: &[StageResult]) -> f64 {
    let arm = |a: Arm| -> f64 {
        results
            .iter()
            .filter(|r| r.arm == a)
            .map(|r| r.seconds)
            .sum()
    };
    arm(Arm::Both) + arm(Arm::Reuse).max(arm(Arm::Scratch))
}

/// A stage row's steps/s and wall time: dashes for a stage its folder already held,
/// which this invocation did not time.
fn timing_cells(r: &StageResult) -> (String, String) {
    if !r.timed() {
        return ("–".into(), "–".into());
    }
    (
        format!("{:.0}", r.outcome.steps_per_second),
        format!("{:.1}", r.seconds),
    )
}

/// The run's summary in Markdown, naming the renderer its stages store.
pub fn summary(results: &[StageResult], seconds: f64) -> Result<String> {
    let mut s = String::from(
        "# Curriculum summary\n\n| arm | stage | episodes | mean reward, last 20 | mean steps, last 20 | steps/s | wall s |\n|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let (reward, steps) = r.last_means(20);
        let (rate, wall) = timing_cells(r);
        s += &format!(
            "| {} | {} | {} | {:.1} | {:.1} | {rate} | {wall} |\n",
            r.arm,
            r.stage,
            r.outcome.episodes.len(),
            reward,
            steps,
        );
    }
    if !results.iter().all(StageResult::timed) {
        s += "\n–: the folder already held the whole stage; this invocation continued the run and did not time it.\n";
    }
    s += &format!("\nTotal wall time: {seconds:.1} s.\n");
    let dirs: Vec<(String, PathBuf)> = results
        .iter()
        .map(|r| (dir_name(&r.dir), r.dir.clone()))
        .collect();
    s += &crate::store::run::renderer_line(&dirs)?;
    Ok(s)
}

/// The last component of a folder, for a summary.
fn dir_name(dir: &Path) -> String {
    dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(arm: Arm, stage: u8, seconds: f64, steps_per_second: f64) -> StageResult {
        StageResult {
            arm,
            stage: format!("stage{stage}"),
            outcome: TrainOutcome {
                episodes: Vec::new(),
                memory: PathBuf::new(),
                steps_per_second,
                restarts: 0,
            },
            dir: PathBuf::from("no-such-folder"),
            seconds,
        }
    }

    #[test]
    fn a_curriculum_is_timed_along_its_slower_arm() {
        let rs = [
            result(Arm::Both, 1, 10.0, 1.0),
            result(Arm::Reuse, 2, 20.0, 1.0),
            result(Arm::Reuse, 3, 30.0, 1.0),
            result(Arm::Scratch, 2, 25.0, 1.0),
            result(Arm::Scratch, 3, 35.0, 1.0),
        ];
        assert_eq!(chain_seconds(&rs), 10.0 + 60.0);
        assert_eq!(chain_seconds(&rs[..3]), 60.0);
    }

    #[test]
    fn a_stage_done_before_a_resume_shows_dashes_not_nan() {
        let rs = [
            result(Arm::Both, 1, 0.0, f64::NAN),
            result(Arm::Reuse, 2, 12.5, 2_000.4),
        ];
        let s = summary(&rs, 12.5).unwrap();
        assert!(!s.contains("NaN"), "{s}");
        assert!(
            s.contains("| both | stage1 | 0 | 0.0 | 0.0 | – | – |"),
            "{s}"
        );
        assert!(
            s.contains("| reuse | stage2 | 0 | 0.0 | 0.0 | 2000 | 12.5 |"),
            "{s}"
        );
        assert!(s.contains("did not time it"), "{s}");
        let timed = summary(&rs[1..], 12.5).unwrap();
        assert!(!timed.contains("did not time it"), "{timed}");
    }
}
