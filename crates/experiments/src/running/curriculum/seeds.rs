//! Curricula over seeds: one child run of this executable per seed, in
//! `<out>/seed-<k>/`, and their summary over seeds.

use super::STAGE_DIRS;
use crate::hosting::agent::Transport;
use crate::store::InputError;
use crate::store::config::Override;
use crate::store::metrics::mean_sd;
use crate::store::write_atomic;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// One curriculum run as a child process of this executable.
#[derive(Debug, Clone)]
pub struct ChildRun {
    /// The curriculum file.
    pub config: PathBuf,
    /// The seed of every stage.
    pub seed: u64,
    /// The run folder.
    pub out: PathBuf,
    /// Episodes per stage, when not the files'.
    pub episodes: Option<u32>,
    /// Changes to the stage files.
    pub overrides: Vec<Override>,
    /// The transport, when not the file's.
    pub transport: Option<Transport>,
}

impl ChildRun {
    /// The command, continuing the run when its folder holds a started one.
    pub fn command(&self) -> Result<std::process::Command> {
        let mut c = crate::hosting::marta_process()?;
        c.arg("curriculum")
            .arg(&self.config)
            .args(["--seed", &self.seed.to_string(), "--out"])
            .arg(&self.out);
        if let Some(e) = self.episodes {
            c.args(["--episodes", &e.to_string()]);
        }
        for o in &self.overrides {
            c.args(["--set", &o.to_arg()]);
        }
        if let Some(t) = self.transport {
            c.args(["--transport", t.name()]);
        }
        if self.started() {
            c.arg("--resume");
        }
        c.stdout(std::process::Stdio::null());
        Ok(c)
    }

    /// Whether its folder holds a started curriculum.
    pub fn started(&self) -> bool {
        self.out.join("stage1").join("config.toml").exists()
    }

    /// Whether its folder holds a finished curriculum (its summary is written last).
    pub fn finished(&self) -> bool {
        self.out.join("claims.md").exists()
    }
}

/// The child runs of `seeds` curricula (`<out>/seed-<k>/`); a started one is an error
/// without `resume`.
pub fn seed_runs(base: &ChildRun, first: u64, seeds: u32, resume: bool) -> Result<Vec<ChildRun>> {
    (0..u64::from(seeds))
        .map(|k| {
            let run = ChildRun {
                seed: first + k,
                out: base.out.join(format!("seed-{}", first + k)),
                ..base.clone()
            };
            if run.started() && !resume {
                return Err(InputError(format!(
                    "{}: holds a run; use --resume to continue it",
                    run.out.display()
                ))
                .into());
            }
            Ok(run)
        })
        .collect()
}

/// Writes the summary over seeds into `<out>/summary.md` and returns it.
pub fn seeds_summary(out: &Path, first: u64, seeds: u32, seconds: f64) -> Result<String> {
    let mut text = format!(
        "# Curriculum summary, {seeds} seeds ({first}..{})\n\n| arm | stage | mean reward, last 20 | mean steps, last 20 |\n|---|---|---|---|\n",
        first + u64::from(seeds) - 1
    );
    for (dir, arm, stage) in STAGE_DIRS {
        let mut rewards = Vec::new();
        let mut steps = Vec::new();
        for k in 0..u64::from(seeds) {
            let c = crate::store::metrics::Curve::read(
                &out.join(format!("seed-{}", first + k))
                    .join(dir)
                    .join("metrics.csv"),
            )?;
            let n = c.reward.len().clamp(1, 20);
            rewards.push(c.reward.iter().rev().take(n).sum::<f64>() / n as f64);
            steps.push(c.steps.iter().rev().take(n).sum::<f64>() / n as f64);
        }
        let (mr, sr) = mean_sd(&rewards);
        let (ms, ss) = mean_sd(&steps);
        text += &format!("| {arm} | {stage} | {mr:.1} ± {sr:.1} | {ms:.1} ± {ss:.1} |\n");
    }
    text +=
        &format!("\n± is the standard deviation over seeds. Total wall time: {seconds:.1} s.\n");
    let dirs: Vec<(String, PathBuf)> = (0..u64::from(seeds))
        .flat_map(|k| {
            let seed = out.join(format!("seed-{}", first + k));
            STAGE_DIRS
                .iter()
                .map(move |(d, _, _)| (format!("seed-{}/{d}", first + k), seed.join(d)))
        })
        .collect();
    text += &crate::store::run::renderer_line(&dirs)?;
    write_atomic(&out.join("summary.md"), text.as_bytes())?;
    Ok(text)
}
