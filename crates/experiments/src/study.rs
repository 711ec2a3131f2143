//! `marta study`: the curriculum over S seeds for each variant of the readings the
//! paper leaves open, each variant a list of config overrides. Every curriculum runs
//! as its own process, a few at a time, into `<out>/<variant>/seed-<k>/`; validation
//! runs on the first seeds of each variant. `study.md` tabulates the claims and the
//! validation verdicts per variant, and `study.png` compares the steps per episode.
//! A stopped study continues where it was: finished runs are kept, started ones resume.

use crate::InputError;
use crate::claims;
use crate::config::{ConfigError, Override};
use crate::curriculum::ChildRun;
use crate::report::{COLORS, Curve, Series, chart, register_font};
use crate::train::Transport;
use crate::validate::{VerdictRow, read_rows};
use crate::viz::{write_atomic, write_png};
use anyhow::{Context, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

/// One variant: a name and the keys it changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Its folder name: letters, digits, `-` and `_`.
    pub name: String,
    /// What it is, for the table.
    #[serde(default)]
    pub about: String,
    /// Dotted stage-file keys and their values (`stage<k>.` limits a key to stage k).
    #[serde(default)]
    pub set: toml::Table,
    /// Seeds of this variant, when not the study's `seeds` (the default reading runs
    /// over more seeds, so that its claims carry narrow intervals).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<u32>,
}

/// The study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudyConfig {
    /// The curriculum file, relative to the study file.
    pub curriculum: PathBuf,
    /// Seeds per variant.
    pub seeds: u32,
    /// The first seed.
    pub first_seed: u64,
    /// Episodes per stage, when not the stage files' (200).
    pub episodes: Option<u32>,
    /// Curricula at a time (0: one per core).
    pub jobs: usize,
    /// The transport of every curriculum.
    pub transport: Transport,
    /// Episodes per validation experiment.
    pub validation_episodes: u32,
    /// Seeds of each variant that are validated (the first ones).
    pub validation_seeds: u32,
    /// The study folder.
    pub out: PathBuf,
    /// The variants, the default first.
    pub variant: Vec<Variant>,
}

impl Default for StudyConfig {
    fn default() -> Self {
        Self {
            curriculum: "curriculum.toml".into(),
            seeds: 5,
            first_seed: 1,
            episodes: None,
            jobs: 0,
            transport: Transport::Inproc,
            validation_episodes: 20,
            validation_seeds: 1,
            out: "runs/study".into(),
            variant: Vec::new(),
        }
    }
}

impl StudyConfig {
    /// The seeds `v` runs over.
    pub fn seeds_of(&self, v: &Variant) -> u32 {
        v.seeds.unwrap_or(self.seeds)
    }

    /// The fewest seeds of any variant.
    fn fewest_seeds(&self) -> u32 {
        self.variant
            .iter()
            .map(|v| self.seeds_of(v))
            .min()
            .unwrap_or(self.seeds)
    }

    /// The run folders of `v`, one per seed.
    pub fn seed_dirs(&self, v: &Variant) -> Vec<PathBuf> {
        (0..u64::from(self.seeds_of(v)))
            .map(|k| seed_dir(&self.out, &v.name, self.first_seed + k))
            .collect()
    }
}

impl Variant {
    /// The variant with each of its overrides checked alone against a stage file.
    fn checked(&self) -> Result<Checked, String> {
        let overrides = self
            .set
            .iter()
            .map(|(k, val)| Override::new(k, val.clone()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| format!("variant `{}`: set.{e}", self.name))?;
        Ok(Checked {
            variant: self.clone(),
            overrides,
        })
    }
}

/// A variant with its overrides checked.
#[derive(Debug, Clone)]
pub struct Checked {
    /// The variant as written.
    pub variant: Variant,
    /// Its overrides.
    pub overrides: Vec<Override>,
}

/// A study file, read and checked: every override of every variant is tried on a
/// stage file, so a bad key stops the study before anything runs.
pub fn load(path: &Path) -> Result<(StudyConfig, Vec<Checked>, PathBuf)> {
    let bad = |message: String| ConfigError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let (cfg, checked) = parse(&text, path)?;
    let curriculum = path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&cfg.curriculum);
    crate::curriculum::CurriculumConfig::load(&curriculum, &[])?;
    for c in &checked {
        crate::curriculum::CurriculumConfig::load(&curriculum, &c.overrides)
            .map_err(|e| bad(format!("variant `{}`: {e}", c.variant.name)))?;
    }
    Ok((cfg, checked, curriculum))
}

/// Parses a study file's text and checks its variants on their own (without the
/// curriculum it names); `path` only labels the errors.
pub fn parse(text: &str, path: &Path) -> Result<(StudyConfig, Vec<Checked>), ConfigError> {
    let bad = |message: String| ConfigError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let cfg: StudyConfig =
        toml::from_str(text).map_err(|e| bad(e.to_string().trim_end().to_string()))?;
    if cfg.variant.is_empty() {
        return Err(bad("no [[variant]]".into()));
    }
    let seeds_ok = |n: u32| (1..=64).contains(&n);
    if !seeds_ok(cfg.seeds)
        || !cfg.variant.iter().all(|v| seeds_ok(cfg.seeds_of(v)))
        || cfg.validation_seeds > cfg.fewest_seeds()
    {
        return Err(bad(
            "`seeds` (of the study and of each variant) must lie in 1..=64 and `validation_seeds` in 0..=seeds".into(),
        ));
    }
    let mut checked = Vec::new();
    for v in &cfg.variant {
        let ok = !v.name.is_empty()
            && v.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok || cfg.variant.iter().filter(|w| w.name == v.name).count() > 1 {
            return Err(bad(format!(
                "variant name `{}`: use a unique name of letters, digits, - and _",
                v.name
            )));
        }
        checked.push(v.checked().map_err(bad)?);
    }
    Ok((cfg, checked))
}

/// A variant's overrides for its runs: nothing is recorded (forty curricula of
/// recordings fill a disk) unless the variant sets `record.episodes` itself.
fn study_overrides(variant: &[Override]) -> Vec<Override> {
    let none = Override {
        key: "record.episodes".into(),
        value: toml::Value::String("none".into()),
    };
    std::iter::once(none)
        .chain(variant.iter().cloned())
        .collect()
}

/// One unit of work.
#[derive(Debug, Clone)]
enum Job {
    /// A curriculum of one variant and seed.
    Train(ChildRun),
    /// Validation of a finished curriculum.
    Validate { run: PathBuf, episodes: u32 },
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
        let mut c = match self {
            Job::Train(r) => r.command()?,
            Job::Validate { run, episodes } => {
                let mut c = crate::marta_process()?;
                // A validation the study did not finish is replaced.
                c.arg("validate")
                    .arg("--force")
                    .arg(run)
                    .arg("--scenarios")
                    .arg(scenarios)
                    .args(["--episodes", &episodes.to_string()]);
                c.stdout(std::process::Stdio::null());
                c
            }
        };
        std::fs::create_dir_all(logs)
            .with_context(|| format!("cannot create {}", logs.display()))?;
        let log = logs.join(format!("{}.log", self.label().replace(['/', ' '], "-")));
        let file = std::fs::File::create(&log)
            .with_context(|| format!("cannot create {}", log.display()))?;
        c.stderr(file);
        c.spawn().context("cannot start a study process")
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

/// The run folder of `variant` and `seed`.
pub fn seed_dir(out: &Path, variant: &str, seed: u64) -> PathBuf {
    out.join(variant).join(format!("seed-{seed}"))
}

/// One curriculum of the study: its variant, seed, folder and overrides, and whether
/// it is validated.
#[derive(Debug, Clone)]
pub struct PlannedRun {
    /// The variant's name.
    pub variant: String,
    /// The seed.
    pub seed: u64,
    /// Its folder, `<out>/<variant>/seed-<k>`.
    pub out: PathBuf,
    /// The overrides of its stage files.
    pub overrides: Vec<Override>,
    /// Whether the study validates it.
    pub validate: bool,
}

/// Every curriculum of the study, variant by variant.
pub fn plan(cfg: &StudyConfig, variants: &[Checked]) -> Vec<PlannedRun> {
    let mut runs = Vec::new();
    for v in variants {
        for k in 0..u64::from(cfg.seeds_of(&v.variant)) {
            let seed = cfg.first_seed + k;
            runs.push(PlannedRun {
                variant: v.variant.name.clone(),
                seed,
                out: seed_dir(&cfg.out, &v.variant.name, seed),
                overrides: study_overrides(&v.overrides),
                validate: k < u64::from(cfg.validation_seeds),
            });
        }
    }
    runs
}

fn jobs(cfg: &StudyConfig, variants: &[Checked], curriculum: &Path) -> Vec<Job> {
    let runs = plan(cfg, variants);
    let train = runs.iter().map(|r| {
        Job::Train(ChildRun {
            config: curriculum.to_path_buf(),
            seed: r.seed,
            out: r.out.clone(),
            episodes: cfg.episodes,
            overrides: r.overrides.clone(),
            transport: Some(cfg.transport),
        })
    });
    let validate = runs.iter().filter(|r| r.validate).map(|r| Job::Validate {
        run: r.out.clone(),
        episodes: cfg.validation_episodes,
    });
    train.chain(validate).collect()
}

/// Episodes one curriculum folder holds so far.
fn episodes_in(dir: &Path) -> u64 {
    crate::curriculum::STAGE_DIRS
        .iter()
        .filter_map(|(d, _, _)| std::fs::read_to_string(dir.join(d).join("metrics.csv")).ok())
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
pub fn claim_folder(cfg: &StudyConfig, resume: bool) -> Result<crate::folder::FolderLock> {
    let lock = crate::folder::claim(&cfg.out, crate::folder::Reuse::from_flags(resume, false))?;
    let record = cfg.out.join("study.toml");
    let mine = toml::to_string_pretty(cfg)?;
    match std::fs::read_to_string(&record) {
        Ok(old) if old != mine => Err(InputError(format!(
            "{}: holds a different study; choose another `out`",
            cfg.out.display()
        ))
        .into()),
        Ok(_) if !resume => Err(InputError(format!(
            "{}: holds this study already; use --resume to continue it",
            cfg.out.display()
        ))
        .into()),
        _ => write_atomic(&record, mine.as_bytes()),
    }?;
    Ok(lock)
}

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
    let mut pending: Vec<Job> = jobs(cfg, variants, curriculum)
        .into_iter()
        .filter(|j| !j.done())
        .collect();
    if batch != 1 {
        train_batched(cfg, &mut pending, batch)?;
    }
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
    crate::interrupt::catch();
    while !pending.is_empty() || !running.is_empty() {
        if crate::interrupt::requested() {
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
            anyhow::bail!("the study's validation found no finished curriculum");
        }
        bar.set_position(episodes_done(variants, cfg).min(total));
        bar.set_message(format!(
            "episodes, {} running, {} waiting",
            running.len(),
            pending.len()
        ));
    }
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    let page = write(cfg, variants, seconds)?;
    Ok((page, seconds))
}

/// Trains every pending curriculum in this process, in batches of `batch` worlds;
/// what is left to run is the validation.
fn train_batched(cfg: &StudyConfig, pending: &mut Vec<Job>, batch: u32) -> Result<()> {
    if !(2..=64).contains(&batch) {
        return Err(crate::InputError(format!("batch = {batch}: use 1 to 64")).into());
    }
    if cfg.transport != Transport::Inproc {
        return Err(crate::InputError(format!(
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
    crate::batch::curricula(&runs, batch as usize)?;
    pending.retain(|j| matches!(j, Job::Validate { .. }));
    Ok(())
}

/// Passes the stop on to the running jobs, waits for them, and reports what was kept.
fn stop(running: Vec<(Job, Child, ProgressBar)>) -> Result<(String, f64)> {
    halt(running);
    Err(crate::Interrupted(
        "the study was stopped; every finished episode is kept; run it again with --resume to continue".into(),
    )
    .into())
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
        return Err(crate::Interrupted(format!(
            "{} was stopped; run the study again with --resume to continue",
            job.label()
        ))
        .into());
    }
    anyhow::bail!("{} failed ({status})", job.label())
}

/// The claims of one variant over its seeds.
fn variant_claims(cfg: &StudyConfig, v: &Variant) -> Result<Vec<claims::Outcome>> {
    claims::measure(&cfg.seed_dirs(v))
}

/// The validation verdicts of one variant, per validated seed.
fn variant_verdicts(cfg: &StudyConfig, name: &str) -> Result<Vec<Vec<VerdictRow>>> {
    (0..u64::from(cfg.validation_seeds))
        .map(|k| read_rows(&seed_dir(&cfg.out, name, cfg.first_seed + k).join("validation.csv")))
        .collect()
}

/// One variant's line of the study table.
pub struct TableRow {
    /// The variant's name.
    pub variant: String,
    /// Its overrides, as `key=value` (none: the defaults).
    pub settings: Vec<String>,
    /// The eight claims over its seeds.
    pub claims: Vec<claims::Outcome>,
    /// Its validation verdicts, per validated seed.
    pub validation: Vec<Vec<VerdictRow>>,
}

/// The study table: each variant's claims and validation, as `study.md` shows them.
pub fn table(cfg: &StudyConfig, variants: &[Checked]) -> Result<Vec<TableRow>> {
    variants
        .iter()
        .map(|v| {
            let name = &v.variant.name;
            Ok(TableRow {
                variant: name.clone(),
                settings: v.overrides.iter().map(Override::to_arg).collect(),
                claims: variant_claims(cfg, &v.variant)?,
                validation: variant_verdicts(cfg, name)?,
            })
        })
        .collect()
}

/// Writes `study.md` and `study.png`; returns the page.
pub fn write(cfg: &StudyConfig, variants: &[Checked], seconds: f64) -> Result<String> {
    let mut s = format!("# Study: {}\n\n", seeds_line(cfg, variants));
    let _ = writeln!(
        s,
        "{} Validation: {} episodes per experiment on the first {} seed(s).\n",
        claims::rule(cfg.fewest_seeds() as usize),
        cfg.validation_episodes,
        cfg.validation_seeds
    );
    s += "| variant | settings | claims held | 1 | 2 | 3 | 4 | 5 | 6 | 7 | 8 | validation as expected |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    let mut details = String::new();
    for (v, row) in variants.iter().zip(table(cfg, variants)?) {
        let TableRow {
            variant: name,
            settings,
            claims: outcomes,
            validation: verdicts,
        } = row;
        let held = outcomes.iter().filter(|o| o.holds()).count();
        let cells: Vec<String> = outcomes
            .iter()
            .map(|o| {
                let (a, b) = o.means();
                let mark = match o.verdict {
                    claims::Verdict::Holds => "✓",
                    claims::Verdict::Fails(_) => "✗",
                    claims::Verdict::NoVerdict { agrees: true } => "↑",
                    claims::Verdict::NoVerdict { agrees: false } => "↓",
                };
                format!("{mark} {a:.0}/{b:.0}")
            })
            .collect();
        let settings = if settings.is_empty() {
            "defaults".to_string()
        } else {
            settings
                .iter()
                .map(|o| format!("`{o}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let passed: Vec<String> = verdicts
            .iter()
            .map(|rows| {
                let ok: Vec<&str> = rows
                    .iter()
                    .filter(|r| r.pass)
                    .map(|r| r.experiment.as_str())
                    .collect();
                format!("{}/{} ({})", ok.len(), rows.len(), ok.join(" "))
            })
            .collect();
        let _ = writeln!(
            s,
            "| {name} | {settings} | {held}/8 | {} | {} |",
            cells.join(" | "),
            passed.join("; ")
        );
        let _ = writeln!(details, "\n## {name}\n\n{}\n", v.variant.about);
        details += &claims::table(&outcomes);
        for (k, rows) in verdicts.iter().enumerate() {
            let _ = writeln!(
                details,
                "\nValidation, seed {}:\n\n| exp | judged on | learned | random | still (reference) | unseen | difference [95%] | verdict |\n|---|---|---|---|---|---|---|---|",
                cfg.first_seed + k as u64
            );
            for r in rows {
                let _ = writeln!(
                    details,
                    "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} |",
                    r.experiment,
                    r.judged,
                    r.learned,
                    r.random,
                    r.still,
                    r.unseen,
                    if r.difference.is_empty() {
                        "—"
                    } else {
                        &r.difference
                    },
                    if r.pass {
                        "as expected"
                    } else {
                        "not as expected"
                    }
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "\nEach claim cell: ✓ holds or ✗ fails (under {} seeds, no verdict: ↑ or ↓, whether the mean difference points the claimed way), then the two means compared (greater side / smaller side).",
        claims::MIN_SEEDS
    );
    s += &details;
    let _ = writeln!(s, "\nWall time of this invocation: {seconds:.0} s.");
    write_atomic(&cfg.out.join("study.md"), s.as_bytes())?;
    figure(cfg, variants)?;
    Ok(s)
}

/// Writes `study.png`: steps per episode of every variant (mean over seeds of the
/// moving average), one chart per stage folder.
pub fn figure(cfg: &StudyConfig, variants: &[Checked]) -> Result<PathBuf> {
    register_font();
    let (w, h) = (1800u32, 900u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let panes = root.split_evenly((2, 3));
        let layout = [
            (0, "stage1"),
            (1, "reuse-stage2"),
            (2, "reuse-stage3"),
            (4, "scratch-stage2"),
            (5, "scratch-stage3"),
        ];
        for (pane, dir) in layout {
            let mut series = Vec::new();
            for (i, v) in variants.iter().enumerate() {
                let seeds = cfg
                    .seed_dirs(&v.variant)
                    .iter()
                    .map(|d| Curve::read(&d.join(dir).join("metrics.csv")).map(|c| c.steps))
                    .collect::<Result<Vec<_>>>()?;
                series.push(Series {
                    label: v.variant.name.clone(),
                    color: COLORS[i % COLORS.len()],
                    seeds,
                });
            }
            chart(
                &panes[pane],
                &format!("Steps per episode, {dir}"),
                "steps",
                &series,
                false,
            )?;
        }
        root.present()?;
    }
    let path = cfg.out.join("study.png");
    write_png(&path, w, h, &buf, 1)?;
    Ok(path)
}

/// Reads the study recorded in `dir` (its `study.toml`), with its variants checked.
pub fn open(dir: &Path) -> Result<(StudyConfig, Vec<Checked>)> {
    let path = dir.join("study.toml");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: not a study folder", dir.display()))?;
    let mut cfg: StudyConfig = toml::from_str(&text).map_err(|e| ConfigError::Parse {
        path: path.clone(),
        message: e.to_string().trim_end().to_string(),
    })?;
    cfg.out = dir.to_path_buf();
    let variants = cfg
        .variant
        .iter()
        .map(|v| {
            v.checked()
                .map_err(|e| InputError(format!("{}: {e}", path.display())).into())
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((cfg, variants))
}

/// The study's part of the results page: its table, its figure (copied into `img`)
/// and the rule for defaults applied to it.
pub fn results_section(dir: &Path, img: &Path) -> Result<String> {
    let (cfg, variants) = open(dir)?;
    let page = std::fs::read_to_string(dir.join("study.md"))
        .with_context(|| format!("{}: the study has not finished", dir.display()))?;
    let bytes = std::fs::read(dir.join("study.png"))
        .with_context(|| format!("{}: no study.png", dir.display()))?;
    write_atomic(&img.join("study.png"), &bytes)?;
    let table_end = page.find("\n## ").unwrap_or(page.len());
    let body = page[..table_end]
        .split_once('\n')
        .map_or("", |(_, rest)| rest)
        .trim();
    let mut s = format!("\n## The study: {}\n\n", seeds_line(&cfg, &variants));
    let _ = writeln!(
        s,
        "Made by `marta study` (`configs/study.toml`) into {}.\n",
        dir.display()
    );
    s += body;
    s += "\n\n![steps per episode of every variant](img/study.png)\n\n";
    s += RULE_FOR_DEFAULTS;
    s += &defaults_in_use(&cfg, &variants)?;
    s += &unreproduced(&cfg, &variants)?;
    Ok(s)
}

/// A setting's value as the config files write it.
fn reading<T: Serialize>(v: &T) -> String {
    toml::Value::try_from(v)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}

/// How the defaults were chosen, for the results page.
const RULE_FOR_DEFAULTS: &str = "## The rule for defaults\n\nA default follows the paper's text where the text is explicit (`limits = end`, a small stage-1\nfield of view, no curiosity in stage 1, a reward for each new row, α, γ and the ε schedule). Where\nthe text admits several readings, the authors' public experiment code decides (curiosity through\nthe reward, counted over the episode; the motor reward on the winner after the move; the\nattentional actions relative to the fovea; the head reset to 0/0). Where both are silent the choice\nis ours. No default was chosen by its results: every other reading is a variant above.\n";

/// What the study's default variant ran with: every reading, from its stage-3 file.
fn defaults_in_use(cfg: &StudyConfig, variants: &[Checked]) -> Result<String> {
    let Some(default) = variants.iter().find(|v| v.overrides.is_empty()) else {
        return Ok(String::new());
    };
    let file = seed_dir(&cfg.out, &default.variant.name, cfg.first_seed)
        .join("reuse-stage3")
        .join("config.toml");
    let stage = crate::config::StageConfig::load(&file)?;
    let c = &stage.cognition;
    let readings = [
        ("curiosity_mode", reading(&c.curiosity_mode)),
        ("curiosity_scope", reading(&c.curiosity_scope)),
        ("motor_reward", reading(&c.motor_reward)),
        ("attentional_actions", reading(&c.attentional_actions)),
        ("top_down_credit", reading(&c.top_down_credit)),
        ("goals", reading(&c.goals)),
        ("limits", reading(&c.limits)),
    ];
    let listed: Vec<String> = readings
        .iter()
        .map(|(k, v)| format!("`{k} = \"{v}\"`"))
        .collect();
    Ok(format!(
        "\nThe `{}` variant ran with {}, `top_down_gain = {}` and `start_pitch = {}`, the values of the stage files.\n",
        default.variant.name,
        listed.join(", "),
        stage.attention.top_down_gain,
        stage.world.marta.start_pitch
    ))
}

/// `12 variants: default over 20 seeds, the others over 5`.
fn seeds_line(cfg: &StudyConfig, variants: &[Checked]) -> String {
    let counts: Vec<String> = variants
        .iter()
        .map(|v| format!("{} over {}", v.variant.name, cfg.seeds_of(&v.variant)))
        .collect();
    let all_same = variants
        .iter()
        .all(|v| cfg.seeds_of(&v.variant) == cfg.seeds);
    if all_same {
        format!("{} variants × {} seeds", variants.len(), cfg.seeds)
    } else {
        format!("{} variants (seeds: {})", variants.len(), counts.join(", "))
    }
}

/// The claims that no variant makes hold.
fn unreproduced(cfg: &StudyConfig, variants: &[Checked]) -> Result<String> {
    let mut held = [false; claims::CLAIMS.len()];
    for v in variants {
        for (i, o) in variant_claims(cfg, &v.variant)?.iter().enumerate() {
            held[i] |= o.holds();
        }
    }
    let none: Vec<String> = claims::CLAIMS
        .iter()
        .zip(held)
        .filter(|(_, h)| !h)
        .map(|(c, _)| c.number.to_string())
        .collect();
    Ok(if none.is_empty() {
        "\nEvery claim holds under at least one reading.\n".into()
    } else {
        format!(
            "\nNo reading makes claims {} hold; the diagnostics above give the measured cause of each failure.\n",
            none.join(", ")
        )
    })
}

/// A study as `marta study` and `marta.study` ask for it.
#[derive(Debug, Clone)]
pub struct StudyRequest {
    /// The study file.
    pub config: PathBuf,
    /// Overrides the seeds per variant.
    pub seeds: Option<u32>,
    /// Overrides the episodes per stage.
    pub episodes: Option<u32>,
    /// Overrides the study folder.
    pub out: Option<PathBuf>,
    /// The validation scenarios.
    pub scenarios: PathBuf,
    /// Continue a stopped study.
    pub resume: bool,
    /// Replace what the folder holds, after moving it aside.
    pub force: bool,
    /// Train the curricula in this process in batches of this many worlds (1: each
    /// curriculum in its own process).
    pub batch: u32,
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
        let _lock = crate::folder::claim_if_forced(&cfg.out, self.force)?;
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
