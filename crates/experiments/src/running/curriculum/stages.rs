//! The stages of a curriculum: stage 1, then both arms (reuse and from scratch), each
//! stage trained on the curriculum's transport, and the run's summary.

use super::CurriculumConfig;
use super::plan::{Arm, Part, Plan};
use crate::hosting::agent::{TrainOutcome, Transport};
use crate::store::config::StageConfig;
use crate::store::write_atomic;
use crate::store::{AppError, Result};
use marta_vocab::Stage;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One trained stage of one arm.
#[derive(Debug)]
pub struct StageResult {
    /// Its arm (stage 1: both).
    pub arm: Arm,
    /// The stage.
    pub stage: Stage,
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
    tracing::info!(
        stage = cfg.stage.number(),
        arm = arm.name(),
        "already complete"
    );
    let outcome = TrainOutcome {
        episodes: done,
        memory,
        steps_per_second: f64::NAN,
        restarts: 0,
    };
    Ok(Some(StageResult {
        arm,
        stage: cfg.stage,
        outcome,
        dir: dir.to_path_buf(),
        seconds: 0.0,
    }))
}

fn train_stage(
    cfg: &StageConfig,
    dir: &Path,
    from: Option<&Path>,
    transport: Transport,
    arm: Arm,
    resume: bool,
) -> Result<StageResult> {
    if let Some(r) = completed(cfg, dir, from, arm, resume)? {
        return Ok(r);
    }
    let t = Instant::now();
    let resume = resume && dir.join("config.toml").exists();
    let outcome = crate::running::train::run_on(cfg, dir, from, transport, resume)?;
    Ok(StageResult {
        arm,
        stage: cfg.stage,
        outcome,
        dir: dir.to_path_buf(),
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// The jobs of `arm` in the plan, in `<out>/<arm>-stage<k>`, on the curriculum's
/// transport: a job that reuses starts from the memory of the job before it.
fn chain(
    cfg: &CurriculumConfig,
    stages: &[StageConfig; 3],
    plan: &Plan,
    arm: Arm,
    first: &StageResult,
    resume: bool,
) -> Result<Vec<StageResult>> {
    let mut done: Vec<(usize, StageResult)> = Vec::new();
    for k in plan.chain(arm) {
        let job = plan.jobs[k];
        let from = match job.after {
            Some(a) if job.reuses && a == 0 => Some(first.outcome.memory.clone()),
            Some(a) if job.reuses => done
                .iter()
                .find(|(j, _)| *j == a)
                .map(|(_, r)| r.outcome.memory.clone()),
            _ => None,
        };
        let stage = &stages[usize::from(job.stage.number()) - 1];
        let dir = cfg.out.join(arm.dir(job.stage));
        let r = train_stage(stage, &dir, from.as_deref(), cfg.transport, arm, resume)?;
        done.push((k, r));
    }
    Ok(done.into_iter().map(|(_, r)| r).collect())
}

/// Runs the curriculum; returns every stage of both arms and the total wall time.
/// With `resume`, completed stages are kept and a stopped one continues from its
/// checkpoint.
pub fn run(
    cfg: &CurriculumConfig,
    stages: &[StageConfig; 3],
    resume: bool,
) -> Result<(Vec<StageResult>, f64)> {
    run_part(cfg, stages, Part::All, resume)
}

/// Runs `part` of the curriculum (see [`run`]); an arm needs stage 1 in the folder,
/// and only the whole curriculum writes the summary.
pub fn run_part(
    cfg: &CurriculumConfig,
    stages: &[StageConfig; 3],
    part: Part,
    resume: bool,
) -> Result<(Vec<StageResult>, f64)> {
    let started = Instant::now();
    let out = &cfg.out;
    let has_first = out.join("stage1").join("config.toml").exists();
    if resume && !has_first {
        return Err(crate::store::InputError(format!(
            "{}: not a curriculum run to resume",
            out.display()
        ))
        .into());
    }
    if matches!(part, Part::Reuse | Part::Scratch) && !resume {
        return Err(
            crate::store::InputError("an arm continues a run that holds stage 1".into()).into(),
        );
    }
    let _lock =
        crate::store::folder::claim(out, crate::store::folder::Reuse::from_flags(resume, false))?;
    write_atomic(
        &out.join("curriculum.toml"),
        toml::to_string_pretty(cfg)?.as_bytes(),
    )?;
    let plan = Plan::new(cfg.scratch, part);
    let first = train_stage(
        &stages[0],
        &out.join(Arm::Both.dir(Stage::One)),
        None,
        cfg.transport,
        Arm::Both,
        resume,
    )?;
    // Every stage renders on stage 1's backend, even when another one appeared since.
    let mut stages = stages.clone();
    for s in &mut stages[1..] {
        crate::store::run::pin_to_stored(s, &first.dir)?;
    }
    let stages = &stages;
    let arm = |a: Arm| chain(cfg, stages, &plan, a, &first, resume);
    let arms = plan.arms();
    let mut rest = Vec::new();
    match arms[..] {
        [a, b] => {
            // The arms are independent after stage 1; there are two cores.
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
    let mut results = vec![first];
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

    fn result(arm: Arm, stage: Stage, seconds: f64, steps_per_second: f64) -> StageResult {
        StageResult {
            arm,
            stage,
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
            result(Arm::Both, Stage::One, 10.0, 1.0),
            result(Arm::Reuse, Stage::Two, 20.0, 1.0),
            result(Arm::Reuse, Stage::Three, 30.0, 1.0),
            result(Arm::Scratch, Stage::Two, 25.0, 1.0),
            result(Arm::Scratch, Stage::Three, 35.0, 1.0),
        ];
        assert_eq!(chain_seconds(&rs), 10.0 + 60.0);
        assert_eq!(chain_seconds(&rs[..3]), 60.0);
    }

    #[test]
    fn a_stage_done_before_a_resume_shows_dashes_not_nan() {
        let rs = [
            result(Arm::Both, Stage::One, 0.0, f64::NAN),
            result(Arm::Reuse, Stage::Two, 12.5, 2_000.4),
        ];
        let s = summary(&rs, 12.5).unwrap();
        assert!(!s.contains("NaN"), "{s}");
        assert!(s.contains("| both | 1 | 0 | 0.0 | 0.0 | – | – |"), "{s}");
        assert!(
            s.contains("| reuse | 2 | 0 | 0.0 | 0.0 | 2000 | 12.5 |"),
            "{s}"
        );
        assert!(s.contains("did not time it"), "{s}");
        let timed = summary(&rs[1..], 12.5).unwrap();
        assert!(!timed.contains("did not time it"), "{timed}");
    }
}
