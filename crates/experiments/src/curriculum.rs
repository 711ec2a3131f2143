//! `marta curriculum`: the paper's three stages with reuse (each stage starts from the
//! previous stage's procedural memory) and, in parallel after stage 1, the from-scratch
//! ablation of stages 2 and 3.

use crate::InputError;
use crate::config::{ConfigError, Override, StageConfig};
use crate::metrics::mean_sd;
use crate::train::{TrainOutcome, Transport};
use crate::viz::write_atomic;
use anyhow::{Context, Result};
use marta_vocab::Stage;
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
    /// Reads the curriculum file and its three stage files, with `overrides` applied.
    pub fn load(
        path: &Path,
        overrides: &[Override],
    ) -> Result<(Self, [StageConfig; 3]), ConfigError> {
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
            let mut s = StageConfig::load_with(&base.join(rel), overrides)?;
            if usize::from(s.stage.number()) != i + 1 {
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
    let memory = crate::run::memory_path(dir, cfg.stage);
    if !(resume && dir.join("config.toml").exists() && memory.exists()) {
        return Ok(None);
    }
    let done = crate::run::RunDir::open(cfg, dir, from, true)?.done;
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
    let outcome = crate::train::run_on(cfg, dir, from, transport, resume)?;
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
        return Err(crate::InputError(format!(
            "{}: not a curriculum run to resume",
            out.display()
        ))
        .into());
    }
    if matches!(part, Part::Reuse | Part::Scratch) && !resume {
        return Err(crate::InputError("an arm continues a run that holds stage 1".into()).into());
    }
    let _lock = crate::folder::claim(out, crate::folder::Reuse::from_flags(resume, false))?;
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
        crate::run::pin_to_stored(s, &first.dir)?;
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
    s += &crate::run::renderer_line(&dirs)?;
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
        let mut c = crate::marta_process()?;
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
fn seed_runs(base: &ChildRun, first: u64, seeds: u32, resume: bool) -> Result<Vec<ChildRun>> {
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
    let _lock = crate::folder::claim(out, crate::folder::Reuse::from_flags(resume, false))?;
    let started = Instant::now();
    let runs = seed_runs(base, first, seeds, resume)?;
    if batch > 1 {
        crate::batch::curricula(&runs, batch as usize)?;
    } else {
        let mut children = Vec::new();
        for run in &runs {
            children.push((
                run.seed,
                run.command()?
                    .spawn()
                    .context("cannot start a curriculum process")?,
            ));
        }
        for (seed, mut c) in children {
            let st = c.wait()?;
            if !st.success() {
                anyhow::bail!("the curriculum of seed {seed} failed ({st})");
            }
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    seeds_summary(out, first, seeds, seconds)
}

/// Writes the summary over seeds into `<out>/summary.md` and returns it.
fn seeds_summary(out: &Path, first: u64, seeds: u32, seconds: f64) -> Result<String> {
    let mut text = format!(
        "# Curriculum summary, {seeds} seeds ({first}..{})\n\n| arm | stage | mean reward, last 20 | mean steps, last 20 |\n|---|---|---|---|\n",
        first + u64::from(seeds) - 1
    );
    for (dir, arm, stage) in STAGE_DIRS {
        let mut rewards = Vec::new();
        let mut steps = Vec::new();
        for k in 0..u64::from(seeds) {
            let c = crate::report::Curve::read(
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
    text += &crate::run::renderer_line(&dirs)?;
    write_atomic(&out.join("summary.md"), text.as_bytes())?;
    Ok(text)
}

/// A curriculum as `marta curriculum` and `marta.curriculum` ask for it: the file,
/// overrides, and the run folder; one seed in this process or several as children.
#[derive(Debug, Clone)]
pub struct CurriculumRequest {
    /// The curriculum file.
    pub config: PathBuf,
    /// `key=value` overrides of every stage file.
    pub set: Vec<Override>,
    /// Overrides every stage's episodes.
    pub episodes: Option<u32>,
    /// Overrides every stage's seed.
    pub seed: Option<u64>,
    /// Seeds to run (seed, seed + 1, …), in parallel child runs when more than one.
    pub seeds: u32,
    /// Overrides the run folder.
    pub out: Option<PathBuf>,
    /// Overrides the transport.
    pub transport: Option<Transport>,
    /// Continue a stopped curriculum.
    pub resume: bool,
    /// Replace what the folder holds, after moving it aside.
    pub force: bool,
    /// The part to run (one seed only); only the whole writes figures and claims.
    pub part: Part,
    /// Train the seeds' runs in this process in batches of this many worlds (1: each
    /// seed in its own process).
    pub batch: u32,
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
    /// Runs the curriculum, then writes its figures and claims.
    pub fn run(&self) -> Result<CurriculumOutcome> {
        let (mut cfg, mut stages) = CurriculumConfig::load(&self.config, &self.set)?;
        for s in &mut stages {
            s.training.episodes = self.episodes.unwrap_or(s.training.episodes);
            s.training.seed = self.seed.unwrap_or(s.training.seed);
        }
        if let Some(o) = &self.out {
            cfg.out = o.clone();
        }
        cfg.transport = self.transport.unwrap_or(cfg.transport);
        let _lock = crate::folder::claim_if_forced(&cfg.out, self.force)?;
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
                overrides: self.set.clone(),
                transport: self.transport,
            };
            run_seeds(&base, first, self.seeds, self.resume, self.batch)?
        } else {
            let (results, seconds) = run(&cfg, &stages, self.resume)?;
            summary(&results, seconds)?
        };
        let figures = crate::report::figures(&cfg.out, Stage::Three, 60)?;
        let (claims, claims_table, all_claims_hold) = crate::claims::write(&cfg.out)?;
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
