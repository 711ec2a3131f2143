//! The stages of a curriculum: stage 1, then both arms (reuse and from scratch), each
//! stage trained on the curriculum's transport, and the run's summary.

use super::CurriculumConfig;
use crate::hosting::agent::{TrainOutcome, Transport};
use crate::store::InputError;
use crate::store::config::StageConfig;
use crate::store::write_atomic;
use anyhow::Result;
use marta_vocab::Stage;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One trained stage of one arm.
#[derive(Debug)]
pub struct StageResult {
    /// `reuse` or `scratch`.
    pub arm: &'static str,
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
    /// Mean reward and steps over the last `n` episodes.
    pub fn last_means(&self, n: usize) -> (f64, f64) {
        let last: Vec<_> = self.outcome.episodes.iter().rev().take(n).collect();
        let k = last.len().max(1) as f64;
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
    arm: &'static str,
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
    tracing::info!(stage = cfg.stage.number(), arm, "already complete");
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
    arm: &'static str,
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

/// Stages 2 and 3 of one arm, in `<out>/<arm>-stage<k>`: with reuse each starts from
/// the memory of the stage before (`memory1` for stage 2), from scratch from nothing.
fn arm(
    cfg: &CurriculumConfig,
    stages: &[StageConfig; 3],
    arm: &'static str,
    memory1: Option<&Path>,
    resume: bool,
) -> Result<Vec<StageResult>> {
    let mut from = memory1.map(Path::to_path_buf);
    let mut done = Vec::new();
    for stage in &stages[1..] {
        let dir = cfg.out.join(format!("{arm}-stage{}", stage.stage));
        let r = train_stage(stage, &dir, from.as_deref(), cfg.transport, arm, resume)?;
        if memory1.is_some() {
            from = Some(r.outcome.memory.clone());
        }
        done.push(r);
    }
    Ok(done)
}

/// Which part of a curriculum to run: all of it, or one task of it (stage 1, or one
/// arm once stage 1 is in the folder), as a cluster runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Part {
    /// Stage 1, then both arms, then the summary.
    #[default]
    All,
    /// Stage 1 only.
    First,
    /// Stages 2 and 3 from stage 1's memory.
    Reuse,
    /// Stages 2 and 3 from scratch.
    Scratch,
}

impl std::str::FromStr for Part {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        match s {
            "all" => Ok(Part::All),
            "stage1" => Ok(Part::First),
            "reuse" => Ok(Part::Reuse),
            "scratch" => Ok(Part::Scratch),
            _ => Err(InputError(format!(
                "part `{s}`: use all, stage1, reuse or scratch"
            ))),
        }
    }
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
    let first = train_stage(
        &stages[0],
        &out.join("stage1"),
        None,
        cfg.transport,
        "reuse",
        resume,
    )?;
    let memory1 = first.outcome.memory.clone();
    // Every stage renders on stage 1's backend, even when another one appeared since.
    let mut stages = stages.clone();
    for s in &mut stages[1..] {
        crate::store::run::pin_to_stored(s, &first.dir)?;
    }
    let stages = &stages;
    let reuse = || arm(cfg, stages, "reuse", Some(&memory1), resume);
    let scratch = || arm(cfg, stages, "scratch", None, resume);
    let mut results = vec![first];
    match part {
        Part::First => {}
        Part::Reuse => results.extend(reuse()?),
        Part::Scratch => results.extend(scratch()?),
        Part::All if cfg.scratch => {
            // The arms are independent after stage 1; there are two cores.
            let (a, b) = std::thread::scope(|s| {
                let h = s.spawn(scratch);
                let a = reuse();
                (a, h.join())
            });
            results.extend(a?);
            results.extend(b.map_err(|_| anyhow::anyhow!("the scratch arm panicked"))??);
        }
        Part::All => results.extend(reuse()?),
    }
    let seconds = started.elapsed().as_secs_f64();
    if part == Part::All {
        write_atomic(
            &out.join("summary.md"),
            summary(&results, seconds)?.as_bytes(),
        )?;
    }
    Ok((results, seconds))
}

/// The run's summary in Markdown, naming the renderer its stages store.
pub fn summary(results: &[StageResult], seconds: f64) -> Result<String> {
    let mut s = String::from(
        "# Curriculum summary\n\n| arm | stage | episodes | mean reward, last 20 | mean steps, last 20 | steps/s | wall s |\n|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let (reward, steps) = r.last_means(20);
        s += &format!(
            "| {} | {} | {} | {:.1} | {:.1} | {:.0} | {:.1} |\n",
            if r.stage == Stage::One { "both" } else { r.arm },
            r.stage,
            r.outcome.episodes.len(),
            reward,
            steps,
            r.outcome.steps_per_second,
            r.seconds
        );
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

/// The stage folders of a curriculum run, in table order, with their arm and stage.
pub const STAGE_DIRS: [(&str, &str, Stage); 5] = [
    ("stage1", "both", Stage::One),
    ("reuse-stage2", "reuse", Stage::Two),
    ("reuse-stage3", "reuse", Stage::Three),
    ("scratch-stage2", "scratch", Stage::Two),
    ("scratch-stage3", "scratch", Stage::Three),
];
