//! `marta study` whole: the study's curricula (in child processes, or batched in this
//! process), their validation, then `study.md` and `study.png`.

use crate::commands::curriculum::curricula;
use crate::hosting::agent::Transport;
use crate::presenting::study::write;
use crate::running::curriculum::ChildRun;
use crate::running::study::schedule::{self, Job, claim_folder};
use crate::running::study::{Checked, StudyConfig, load};
use crate::store::Result;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs the study (continuing it with `resume`) and writes `study.md` and `study.png`;
/// returns the page and the wall time in seconds.
pub fn run(
    cfg: &StudyConfig,
    variants: &[Checked],
    curriculum: &Path,
    scenarios: &Path,
    resume: bool,
    batch: u32,
) -> Result<(String, f64)> {
    let started = Instant::now();
    let _lock = claim_folder(cfg, resume)?;
    let mut pending = schedule::pending(cfg, variants, curriculum);
    if batch != 1 {
        train_batched(cfg, &mut pending, batch)?;
    }
    if let Err(e) = schedule::run(cfg, variants, scenarios, pending) {
        // A stopped study still tabulates the variants it finished.
        if e.exit_code() == 130
            && !crate::presenting::study::finished(cfg, variants)
                .0
                .is_empty()
        {
            write(cfg, variants, started.elapsed().as_secs_f64())?;
        }
        return Err(e);
    }
    let seconds = started.elapsed().as_secs_f64();
    let page = write(cfg, variants, seconds)?;
    Ok((page, seconds))
}

/// Trains every pending curriculum in this process, in batches of `batch` worlds;
/// what is left to run is the validation.
fn train_batched(cfg: &StudyConfig, pending: &mut Vec<Job>, batch: u32) -> Result<()> {
    if !(2..=64).contains(&batch) {
        return Err(crate::store::InputError(format!("batch = {batch}: use 1 to 64")).into());
    }
    if cfg.transport != Transport::Inproc {
        return Err(crate::store::InputError(format!(
            "--batch trains in this process; the study's transport is {}",
            cfg.transport.name()
        ))
        .into());
    }
    let runs: Vec<ChildRun> = pending
        .iter()
        .filter_map(|j| match j {
            Job::Train(r) => Some(r.clone()),
            Job::Validate { .. } => None,
        })
        .collect();
    curricula(&runs, batch as usize)?;
    pending.retain(|j| matches!(j, Job::Validate { .. }));
    Ok(())
}

/// A study as `marta study` and `marta.study` ask for it.
#[derive(Debug, Clone, clap::Args)]
pub struct StudyRequest {
    /// The study file.
    #[arg(default_value = crate::running::study::DEFAULT_FILE)]
    pub config: PathBuf,
    /// Override the seeds per variant.
    #[arg(long)]
    pub seeds: Option<u32>,
    /// Override the episodes per stage.
    #[arg(long)]
    pub episodes: Option<u32>,
    /// Override the study folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The validation scenarios.
    #[arg(long, default_value = crate::running::validate::SCENARIOS)]
    pub scenarios: PathBuf,
    /// Continue a stopped study in its folder.
    #[arg(long)]
    pub resume: bool,
    /// Replace what the output folder holds, after moving it to `<folder>.old-<time>`.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Train the curricula in this process, this many worlds stepped together (the
    /// files are those of separate runs).
    #[arg(long, default_value_t = 1)]
    pub batch: u32,
    /// A profile whose overrides every variant takes before its own: a built-in name
    /// (`authors-mechanics`) or a profile file.
    #[arg(long, value_name = "NAME", value_parser = crate::store::profile::Profile::parse)]
    pub profile: Option<crate::store::profile::Profile>,
}

/// What a study left.
#[derive(Debug)]
pub struct StudyOutcome {
    /// The study folder.
    pub out: PathBuf,
    /// `study.md`'s text.
    pub page: String,
    /// Curriculum runs in the study.
    pub runs: u32,
    /// Wall time, seconds.
    pub seconds: f64,
}

impl StudyRequest {
    /// The study's settings and variants with this request's overrides, and the
    /// curriculum file.
    pub fn resolve(&self) -> Result<(StudyConfig, Vec<Checked>, PathBuf)> {
        let (mut cfg, mut variants, curriculum) = load(&self.config)?;
        if let Some(n) = self.seeds {
            // `--seeds` sets every variant's seeds.
            cfg.seeds = n;
            cfg.variant.iter_mut().for_each(|v| v.seeds = None);
            variants.iter_mut().for_each(|v| v.variant.seeds = None);
        }
        if let Some(p) = &self.profile {
            for v in &mut variants {
                v.overrides = crate::store::profile::Profile::then(Some(p), &v.overrides);
            }
        }
        cfg.validation_seeds = cfg.validation_seeds.min(cfg.fewest_seeds());
        cfg.episodes = self.episodes.or(cfg.episodes);
        if let Some(o) = &self.out {
            cfg.out = o.clone();
        }
        Ok((cfg, variants, curriculum))
    }

    /// Runs the study in parallel child processes and writes `study.md`.
    pub fn run(&self) -> Result<StudyOutcome> {
        let (cfg, variants, curriculum) = self.resolve()?;
        let _lock = crate::store::folder::claim_if_forced(&cfg.out, self.force)?;
        let (page, seconds) = run(
            &cfg,
            &variants,
            &curriculum,
            &self.scenarios,
            self.resume,
            self.batch,
        )?;
        Ok(StudyOutcome {
            runs: variants.iter().map(|v| cfg.seeds_of(&v.variant)).sum(),
            out: cfg.out,
            page,
            seconds,
        })
    }
}
