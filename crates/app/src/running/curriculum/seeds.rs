//! Curricula over seeds: one child run of this executable per seed, in
//! `<out>/seed-<k>/`, and their summary over seeds.

use super::CurriculumConfig;
use crate::hosting::agent::Transport;
use crate::store::InputError;
use crate::store::config::Override;
use crate::store::metrics::mean_sd;
use crate::store::write_atomic;
use crate::store::{IoContext, Result};
use std::path::{Path, PathBuf};

/// One curriculum run as a child process of this executable (`marta run -`, which
/// resumes the run when its folder holds a started one).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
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
    #[serde(default)]
    pub overrides: Vec<Override>,
    /// The transport, when not the file's.
    pub transport: Option<Transport>,
}

impl crate::hosting::child::Request for ChildRun {
    const KIND: &'static str = "curriculum";

    fn label(&self) -> String {
        format!("curriculum-seed-{}", self.seed)
    }
}

impl ChildRun {
    /// Starts the child with its standard output discarded; `setup` sets the rest.
    pub fn spawn(
        &self,
        setup: impl FnOnce(&mut std::process::Command),
    ) -> Result<std::process::Child> {
        crate::hosting::child::spawn(self, |c| {
            c.stdout(std::process::Stdio::null());
            setup(c);
        })
        .about(&self.out, || {
            format!(
                "cannot start the curriculum process of {}",
                self.out.display()
            )
        })
    }

    /// Whether its folder holds a started curriculum: its first stage's folder is
    /// there (a curriculum file that cannot be read has started nothing).
    pub fn started(&self) -> bool {
        std::fs::read_to_string(&self.config)
            .ok()
            .and_then(|t| CurriculumConfig::parse(&t, &self.config).ok())
            .and_then(|c| c.first_dir())
            .is_some_and(|d| self.out.join(d).join("config.toml").exists())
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
    let folders = CurriculumConfig::of_run(out)?.folders();
    for f in &folders {
        let (dir, arm, stage) = (&f.dir, f.arm, &f.stage);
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
            folders.iter().map(move |f| {
                let d = &f.dir;
                (format!("seed-{}/{d}", first + k), seed.join(d))
            })
        })
        .collect();
    text += &crate::store::run::renderer_line(&dirs)?;
    write_atomic(&out.join("summary.md"), text.as_bytes())?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hosting::child::{Request, RequestFile, to_toml};

    #[test]
    fn a_child_run_reads_back_as_its_parent_wrote_it() {
        let run = ChildRun {
            config: "configs/curriculum.toml".into(),
            seed: 7,
            out: "runs/study/default/seed-7".into(),
            episodes: Some(3),
            overrides: vec![
                Override::parse("record.episodes=\"none\"").unwrap(),
                Override::parse("stage1.camera.fov_deg=60.0").unwrap(),
            ],
            transport: Some(Transport::Inproc),
        };
        let text = to_toml(&run).unwrap();
        let file = RequestFile::parse(&text, "stdin".into()).unwrap();
        assert_eq!(file.kind, ChildRun::KIND);
        let back: ChildRun = file.request().unwrap();
        assert_eq!(back.overrides, run.overrides);
        assert_eq!(
            (back.seed, back.episodes, back.transport, &back.out),
            (7, Some(3), Some(Transport::Inproc), &run.out)
        );
    }
}
