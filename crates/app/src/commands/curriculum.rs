//! `marta curriculum` whole: one seed in this process or several as child runs (or
//! batched in this process), then the figures and claims of the run.

use crate::hosting::agent::Transport;
use crate::hosting::record::RecordFlags;
use crate::presenting::report::{PANEL_STEP, figures};
use crate::running::batch::train_curricula;
use crate::running::claims;
use crate::running::curriculum::{
    ChildRun, CurriculumConfig, DEFAULT_FILE, Part, chain_seconds, run, run_part, seed_runs,
    seeds_summary, summary,
};
use crate::store::InputError;
use crate::store::config::Override;
use crate::store::profile::Profile;
use crate::store::write_atomic;
use crate::store::{AppError, Result};
use marta_vocab::Stage;
use std::path::PathBuf;
use std::time::Instant;

/// Runs `seeds` curricula (`<out>/seed-<k>/`): in parallel processes, or with
/// `batch` above 1 in this process, their runs trained in batches of that many
/// worlds. Returns the summary over seeds (mean ± standard deviation of the last-20
/// means), also written to `<out>/summary.md`.
pub fn run_seeds(
    base: &ChildRun,
    first: u64,
    seeds: u32,
    resume: bool,
    batch: u32,
) -> Result<String> {
    let out = &base.out;
    let _lock =
        crate::store::folder::claim(out, crate::store::folder::Reuse::from_flags(resume, false))?;
    let started = Instant::now();
    let runs = seed_runs(base, first, seeds, resume)?;
    if batch > 1 {
        curricula(&runs, batch as usize)?;
    } else {
        let mut children = Vec::new();
        for run in &runs {
            children.push((run.seed, run.spawn(|_| {})?));
        }
        for (seed, mut c) in children {
            let st = c.wait()?;
            if !st.success() {
                return Err(AppError::Failed(format!(
                    "the curriculum of seed {seed} failed ({st})"
                )));
            }
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    seeds_summary(out, first, seeds, seconds)
}

/// A curriculum as `marta curriculum` and `marta.curriculum` ask for it: the file,
/// overrides, and the run folder; one seed in this process or several as children.
#[derive(Debug, Clone, clap::Args)]
pub struct CurriculumRequest {
    /// The curriculum file.
    #[arg(default_value = DEFAULT_FILE)]
    pub config: PathBuf,
    /// Change a key of the stage files: `section.key=value` in every stage,
    /// `stage<k>.section.key=value` in one (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse)]
    pub set: Vec<Override>,
    /// A profile's overrides, before `--set`: a built-in name (`authors-mechanics`)
    /// or a profile file.
    #[arg(long, value_name = "NAME", value_parser = Profile::parse)]
    pub profile: Option<Profile>,
    /// Override every stage's episodes.
    #[arg(long)]
    pub episodes: Option<u32>,
    /// Override every stage's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run this many seeds (seed, seed + 1, …) in parallel processes, into
    /// `<out>/seed-<k>/`, and summarise them together.
    #[arg(long, default_value_t = 1)]
    pub seeds: u32,
    /// Override the run folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the curriculum's transport.
    #[arg(long)]
    pub transport: Option<Transport>,
    /// Continue a stopped curriculum in its run folder (completed stages are kept).
    #[arg(long)]
    pub resume: bool,
    /// Replace what the output folder holds, after moving it to `<folder>.old-<time>`.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// The part to run (one seed only); only the whole writes figures and claims.
    #[arg(skip)]
    pub part: Part,
    /// Train the seeds' runs in this process, this many worlds stepped together
    /// (with --seeds; the files are those of separate runs).
    #[arg(long, default_value_t = 1)]
    pub batch: u32,
    /// What to record and serve live.
    #[command(flatten)]
    pub record: RecordFlags,
}

impl Default for CurriculumRequest {
    /// What `marta` runs without a command: the default curriculum file, one seed,
    /// every setting its files'.
    fn default() -> Self {
        Self {
            config: DEFAULT_FILE.into(),
            set: Vec::new(),
            profile: None,
            episodes: None,
            seed: None,
            seeds: 1,
            out: None,
            transport: None,
            resume: false,
            force: false,
            part: Part::All,
            batch: 1,
            record: RecordFlags::default(),
        }
    }
}

/// What a curriculum left: its folder, its summary, figures and claims.
#[derive(Debug)]
pub struct CurriculumOutcome {
    /// The run folder.
    pub out: PathBuf,
    /// The summary of the stages (or of the seeds).
    pub summary: String,
    /// The figures written.
    pub figures: Vec<PathBuf>,
    /// `claims.md`.
    pub claims: PathBuf,
    /// The claims table.
    pub claims_table: String,
    /// Whether every claim holds.
    pub all_claims_hold: bool,
}

impl CurriculumRequest {
    /// What a child run asks for: one seed into its folder, resumed when the folder
    /// holds a started run.
    pub fn child(run: ChildRun) -> Self {
        Self {
            resume: run.started(),
            config: run.config,
            set: run.overrides,
            episodes: run.episodes,
            seed: Some(run.seed),
            out: Some(run.out),
            transport: run.transport,
            ..Self::default()
        }
    }

    /// Runs the curriculum, then writes its figures and claims.
    pub fn run(&self) -> Result<CurriculumOutcome> {
        let mut set = Profile::then(self.profile.as_ref(), &self.set);
        set.extend(self.record.overrides()?);
        let (mut cfg, mut stages) = CurriculumConfig::load(&self.config, &set)?;
        for s in &mut stages {
            s.training.episodes = self.episodes.unwrap_or(s.training.episodes);
            s.training.seed = self.seed.unwrap_or(s.training.seed);
        }
        if let Some(o) = &self.out {
            cfg.out = o.clone();
        }
        cfg.transport = self.transport.unwrap_or(cfg.transport);
        let _lock = crate::store::folder::claim_if_forced(&cfg.out, self.force)?;
        if !(1..=64).contains(&self.seeds) {
            return Err(InputError(format!("seeds = {}: use 1 to 64", self.seeds)).into());
        }
        check_batch(self.batch, self.seeds, self.part, self.transport)?;
        if self.part != Part::All {
            if self.seeds > 1 {
                return Err(InputError("a part of a curriculum is one seed's".into()).into());
            }
            let (results, seconds) = run_part(&cfg, &stages, self.part, self.resume)?;
            return Ok(CurriculumOutcome {
                summary: summary(&results, seconds)?,
                out: cfg.out,
                figures: Vec::new(),
                claims: PathBuf::new(),
                claims_table: String::new(),
                all_claims_hold: false,
            });
        }
        let summary = if self.seeds > 1 {
            let first = stages[0].training.seed;
            let base = ChildRun {
                config: self.config.clone(),
                seed: first,
                out: cfg.out.clone(),
                episodes: self.episodes,
                overrides: set.clone(),
                transport: self.transport,
            };
            run_seeds(&base, first, self.seeds, self.resume, self.batch)?
        } else {
            let (results, seconds) = run(&cfg, &stages, self.resume)?;
            summary(&results, seconds)?
        };
        let figures = figures(&cfg.out, Stage::Three, PANEL_STEP)?;
        let (claims, claims_table, all_claims_hold) = claims::write(&cfg.out)?;
        Ok(CurriculumOutcome {
            out: cfg.out,
            summary,
            figures,
            claims,
            claims_table,
            all_claims_hold,
        })
    }
}

/// `--batch` is 1 to 64, batches the runs of several seeds, and trains in this
/// process.
fn check_batch(batch: u32, seeds: u32, part: Part, transport: Option<Transport>) -> Result<()> {
    let bad = |m: String| Err(InputError(m).into());
    if !(1..=64).contains(&batch) {
        return bad(format!("batch = {batch}: use 1 to 64"));
    }
    if batch == 1 {
        return Ok(());
    }
    if seeds < 2 || part != Part::All {
        return bad(
            "--batch trains the runs of several seeds together: use it with --seeds 2 or more"
                .into(),
        );
    }
    match transport {
        None | Some(Transport::Inproc) => Ok(()),
        Some(t) => bad(format!(
            "--batch trains in this process; it cannot run on the {} transport",
            t.name()
        )),
    }
}

/// Runs whole curricula in this process (each one as its child run would, into its
/// own folder: the stage folders, the summary, figures and claims), every stage of
/// every curriculum trained in batches of up to `width` runs (see
/// [`train_curricula`]); the curricula's summaries, figures and claims are written
/// over the cores, each into its own folder. Returns the wall time.
pub fn curricula(runs: &[ChildRun], width: usize) -> Result<f64> {
    let mut trained = train_curricula(runs, width)?;
    let seconds = trained.seconds;
    crate::running::batch::each_mut(&mut trained.runs, |(cfg, rs)| {
        write_atomic(
            &cfg.out.join("summary.md"),
            summary(rs, chain_seconds(rs))?.as_bytes(),
        )?;
        figures(&cfg.out, Stage::Three, PANEL_STEP)?;
        claims::write(&cfg.out)
    })?;
    drop(trained);
    Ok(seconds)
}
