//! `marta curriculum`: the paper's three stages with reuse (each stage starts from the
//! previous stage's procedural memory) and, in parallel after stage 1, the from-scratch
//! ablation of stages 2 and 3.

use crate::config::{ConfigError, StageConfig};
use crate::train::{TrainOutcome, Transport};
use crate::viz::write_atomic;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The curriculum file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurriculumConfig {
    /// The three stage files, relative to the curriculum file.
    pub stages: [PathBuf; 3],
    /// Overrides every stage's `training.seed`.
    pub seed: Option<u64>,
    /// Overrides every stage's `training.episodes`.
    pub episodes: Option<u32>,
    /// Run the from-scratch ablation of stages 2 and 3 as well.
    pub scratch: bool,
    /// Transport of every stage.
    pub transport: Transport,
    /// The run folder.
    pub out: PathBuf,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        Self {
            stages: [
                "stage1.toml".into(),
                "stage2.toml".into(),
                "stage3.toml".into(),
            ],
            seed: None,
            episodes: None,
            scratch: true,
            transport: Transport::Processes,
            out: "runs/curriculum".into(),
        }
    }
}

impl CurriculumConfig {
    /// Reads the curriculum file and its three stage files.
    pub fn load(path: &Path) -> Result<(Self, [StageConfig; 3]), ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        let cfg: Self = toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut stages = Vec::with_capacity(3);
        for (i, rel) in cfg.stages.iter().enumerate() {
            let mut s = StageConfig::load(&base.join(rel))?;
            if usize::from(s.stage) != i + 1 {
                return Err(ConfigError::Invalid {
                    path: path.to_path_buf(),
                    reason: marta_sim::InvalidValue::new(
                        format!("stages[{i}]"),
                        format!(
                            "{} is a stage-{} file, expected stage {}",
                            rel.display(),
                            s.stage,
                            i + 1
                        ),
                    ),
                });
            }
            if let Some(seed) = cfg.seed {
                s.training.seed = seed;
            }
            if let Some(e) = cfg.episodes {
                s.training.episodes = e;
            }
            stages.push(s);
        }
        let stages: [StageConfig; 3] = stages.try_into().map_err(|_| ConfigError::Parse {
            path: path.to_path_buf(),
            message: "three stages are needed".into(),
        })?;
        Ok((cfg, stages))
    }
}

/// One trained stage of one arm.
#[derive(Debug)]
pub struct StageResult {
    /// `reuse` or `scratch`.
    pub arm: &'static str,
    /// Stage 1–3.
    pub stage: u8,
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

fn train_stage(
    cfg: &StageConfig,
    dir: &Path,
    from: Option<&Path>,
    transport: Transport,
    arm: &'static str,
) -> Result<StageResult> {
    let t = Instant::now();
    let outcome = match transport {
        Transport::Inproc => crate::train::run(cfg, dir, from)?,
        t => crate::launcher::run(cfg, dir, from, t, None)?,
    };
    Ok(StageResult {
        arm,
        stage: cfg.stage,
        outcome,
        dir: dir.to_path_buf(),
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// Runs the curriculum; returns every stage of both arms and the total wall time.
pub fn run(cfg: &CurriculumConfig, stages: &[StageConfig; 3]) -> Result<(Vec<StageResult>, f64)> {
    let started = Instant::now();
    let out = &cfg.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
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
    )?;
    let memory1 = first.outcome.memory.clone();
    let reuse = || -> Result<Vec<StageResult>> {
        let s2 = train_stage(
            &stages[1],
            &out.join("reuse-stage2"),
            Some(&memory1),
            cfg.transport,
            "reuse",
        )?;
        let m2 = s2.outcome.memory.clone();
        let s3 = train_stage(
            &stages[2],
            &out.join("reuse-stage3"),
            Some(&m2),
            cfg.transport,
            "reuse",
        )?;
        Ok(vec![s2, s3])
    };
    let scratch = || -> Result<Vec<StageResult>> {
        let s2 = train_stage(
            &stages[1],
            &out.join("scratch-stage2"),
            None,
            cfg.transport,
            "scratch",
        )?;
        let s3 = train_stage(
            &stages[2],
            &out.join("scratch-stage3"),
            None,
            cfg.transport,
            "scratch",
        )?;
        Ok(vec![s2, s3])
    };
    let mut results = vec![first];
    if cfg.scratch {
        // The arms are independent after stage 1; there are two cores.
        let (a, b) = std::thread::scope(|s| {
            let h = s.spawn(scratch);
            let a = reuse();
            (a, h.join())
        });
        results.extend(a?);
        results.extend(b.map_err(|_| anyhow::anyhow!("the scratch arm panicked"))??);
    } else {
        results.extend(reuse()?);
    }
    let seconds = started.elapsed().as_secs_f64();
    write_atomic(
        &out.join("summary.md"),
        summary(&results, seconds).as_bytes(),
    )?;
    Ok((results, seconds))
}

/// The run's summary in Markdown.
pub fn summary(results: &[StageResult], seconds: f64) -> String {
    let mut s = String::from(
        "# Curriculum summary\n\n| arm | stage | episodes | mean reward, last 20 | mean steps, last 20 | steps/s | wall s |\n|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let (reward, steps) = r.last_means(20);
        s += &format!(
            "| {} | {} | {} | {:.1} | {:.1} | {:.0} | {:.1} |\n",
            if r.stage == 1 { "both" } else { r.arm },
            r.stage,
            r.outcome.episodes.len(),
            reward,
            steps,
            r.outcome.steps_per_second,
            r.seconds
        );
    }
    s += &format!("\nTotal wall time: {seconds:.1} s.\n");
    s
}
