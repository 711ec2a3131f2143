//! What each command of the `marta` command line does once its flags are parsed: the
//! checks of flags that only the command line has, the call, and every line it prints
//! to `out` (standard output for the command line). The command line itself only
//! parses flags and calls these.

use crate::commands::curriculum::{CurriculumOutcome, CurriculumRequest};
use crate::commands::study::StudyRequest;
use crate::hosting::actor::{self, ActorArgs, ActorRequest, ClockKind};
use crate::hosting::agent::Transport;
use crate::hosting::free;
use crate::presenting::{
    attention, learners, render, replay as pictures, report, results, stage4, viz,
};
use crate::running::curriculum::ChildRun;
use crate::running::train::{self, TrainRequest};
use crate::running::validate::{self, ValidateRequest};
use crate::running::{bench, claims, replay};
use crate::store::InputError;
use crate::store::config::StageConfig;
use crate::store::{AppError, Result};
use marta_runtime::node::Clock;
use marta_vocab::Stage;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Prints each file on its own indented line.
pub fn files(out: &mut dyn Write, files: &[PathBuf]) -> Result<()> {
    for f in files {
        writeln!(out, "  {}", f.display())?;
    }
    Ok(())
}

/// `marta curriculum`: checks `--seeds` before anything is moved aside, runs the
/// curriculum, and prints its summary, its folder, its figures and its claims.
pub fn curriculum(out: &mut dyn Write, request: CurriculumRequest) -> Result<()> {
    if !(1..=64).contains(&request.seeds) {
        return Err(InputError(format!("--seeds {}: use 1 to 64", request.seeds)).into());
    }
    let o = request.run()?;
    write!(out, "{}", o.summary)?;
    writeln!(out, "run folder: {}", o.out.display())?;
    finish_curriculum(out, &o)
}

/// The end of the main job: the figures and the claims of the run, and where they are.
fn finish_curriculum(out: &mut dyn Write, o: &CurriculumOutcome) -> Result<()> {
    writeln!(out, "results:")?;
    files(out, &o.figures)?;
    write!(out, "{}", o.claims_table)?;
    writeln!(
        out,
        "  {} ({})",
        o.claims.display(),
        if o.all_claims_hold {
            "all claims hold"
        } else {
            "not every claim holds"
        }
    )?;
    Ok(())
}

/// `marta study`: runs the study and prints its page, its size and its files.
pub fn study(out: &mut dyn Write, request: StudyRequest) -> Result<()> {
    let o = request.run()?;
    write!(out, "{}", o.page)?;
    writeln!(out, "study of {} runs in {:.0} s:", o.runs, o.seconds)?;
    files(out, &[o.out.join("study.md"), o.out.join("study.png")])
}

/// `marta claims`: prints the claims page of the runs; an error unless there are
/// enough seeds for a verdict and every claim holds.
pub fn claims(out: &mut dyn Write, runs: &[PathBuf]) -> Result<()> {
    let outcomes = claims::measure(&claims::seed_folders(runs)?)?;
    write!(out, "{}", claims::page(&outcomes))?;
    let seeds = outcomes.first().map_or(0, |o| o.per_seed.len());
    if seeds < claims::MIN_SEEDS {
        return Err(AppError::Failed(format!(
            "no verdict with {seeds} seed(s): a verdict needs {} seeds",
            claims::MIN_SEEDS
        )));
    }
    let failing = outcomes.iter().filter(|o| !o.holds()).count();
    if failing > 0 {
        return Err(AppError::Failed(format!(
            "{failing} of {} claims fail",
            outcomes.len()
        )));
    }
    writeln!(out, "all {} claims hold", outcomes.len())?;
    Ok(())
}

/// `marta replay`: prints what the recording holds; with `png`, writes one step's
/// pictures there; with `verify`, re-simulates the episode (from `memory` when given).
pub fn replay(
    out: &mut dyn Write,
    file: &Path,
    png: Option<&Path>,
    step: Option<u32>,
    verify: bool,
    memory: Option<&Path>,
) -> Result<()> {
    let rec = replay::open(file)?;
    write!(out, "{}", replay::summary(&rec)?)?;
    if let Some(dir) = png {
        files(out, &pictures::export_png(&rec, dir, step)?)?;
    }
    if verify {
        let v = replay::verify(&rec, memory)?;
        match v.mismatch {
            None => writeln!(
                out,
                "verified on {}: all {} recorded steps match the re-simulation bit for bit",
                v.renderer, v.steps
            )?,
            Some((step, why)) => {
                return Err(AppError::Failed(format!(
                    "step {step} does not match the re-simulation: {why}"
                )));
            }
        }
    }
    Ok(())
}

/// What `marta report` draws, as its flags say.
#[derive(Debug, Clone, clap::Args)]
pub struct ReportRequest {
    /// The curriculum run folder.
    #[arg(required_unless_present_any = ["recording", "learners", "stage4"])]
    pub run: Option<PathBuf>,
    /// Draw the panel from this recording instead (at --step, or its last step),
    /// into `<recording>.panel.png`.
    #[arg(long, conflicts_with = "run")]
    pub recording: Option<PathBuf>,
    /// The stage of the panel.
    #[arg(long, default_value = "3", value_parser = parse_stage)]
    pub stage: Stage,
    /// The step of the panel (default 60; for a recording, its last step).
    #[arg(long)]
    pub step: Option<u32>,
    /// Scenario folder for the validation table, written when the run has none yet.
    #[arg(long, default_value = validate::SCENARIOS)]
    pub scenarios: PathBuf,
    /// Episodes per validation experiment, when the table is written here.
    #[arg(long)]
    pub validation_episodes: Option<u32>,
    /// Also write the results page (for example docs/results.md) from the run.
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// The command that made the run, for the results page.
    #[arg(long, default_value = "cargo run --release")]
    pub made_by: String,
    /// A finished study folder to add to the results page, with the rule for defaults.
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// A finished study of the two learners (configs/learners.toml) whose comparison
    /// goes into the results page; without a run folder, only that section is
    /// rewritten.
    #[arg(long, requires = "results")]
    pub learners: Option<PathBuf>,
    /// A finished stage-4 study (configs/study-4.toml, ours) whose section goes into
    /// the results page; without a run folder, only that section is rewritten.
    #[arg(long, requires = "results")]
    pub stage4: Option<PathBuf>,
}

/// A stage from its number on the command line.
pub fn parse_stage(s: &str) -> Result<Stage, InputError> {
    s.parse::<u8>()
        .ok()
        .and_then(|n| Stage::try_from(n).ok())
        .ok_or_else(|| {
            let earlier: Vec<String> = Stage::EARLIER.iter().map(Stage::to_string).collect();
            InputError(format!(
                "`{s}`: use {} or {}",
                earlier.join(", "),
                Stage::LAST
            ))
        })
}

/// `marta report`: the panel of a recording's step into `<recording>.panel.png`, or a
/// run's figures and validation table (and with `results`, the results page); prints
/// the files written.
pub fn report(out: &mut dyn Write, r: &ReportRequest) -> Result<()> {
    if let Some(file) = &r.recording {
        let rec = replay::open(file)?;
        let (w, h, rgb) = pictures::panel(&rec, r.step)?;
        let png = file.with_extension("panel.png");
        viz::write_png(&png, w, h, &rgb, 1)?;
        return files(out, &[png]);
    }
    let Some(run) = &r.run else {
        let Some(page) = &r.results else {
            return Err(InputError("name a run folder or --recording".into()).into());
        };
        if let Some(dir) = &r.learners {
            learners::write_into(page, dir)?;
        }
        if let Some(dir) = &r.stage4 {
            stage4::write_into(page, dir)?;
        }
        writeln!(out, "  {}", page.display())?;
        return Ok(());
    };
    files(
        out,
        &report::write_all(
            run,
            r.stage,
            r.step.unwrap_or(report::PANEL_STEP),
            &r.scenarios,
            r.validation_episodes,
        )?,
    )?;
    if let Some(page) = &r.results {
        let old_page = std::fs::read_to_string(page).unwrap_or_default();
        // The learners' section: made afresh from their study, else the page's own.
        let section = match &r.learners {
            Some(dir) => Some(learners::section(dir)?),
            None => std::fs::read_to_string(page)
                .ok()
                .and_then(|t| learners::MARKS.section_of(&t).map(|s| format!("{s}\n"))),
        };
        let (made_by, study) = (&r.made_by, r.study.as_deref());
        results::write_page(run, page, made_by, study, section.as_deref())?;
        // Stage 4's section: made afresh from its study, else the page's own kept.
        match &r.stage4 {
            Some(dir) => stage4::write_into(page, dir)?,
            None => keep_section(page, &old_page, stage4::MARKS)?,
        }
        writeln!(out, "  {}", page.display())?;
    }
    Ok(())
}

/// Puts back into `page` the section `marks` delimit in `old`, its text before it was
/// regenerated, when it had one.
fn keep_section(page: &Path, old: &str, marks: crate::presenting::marked::Marks) -> Result<()> {
    match marks.section_of(old) {
        Some(s) => marks.put(page, &format!("{s}\n")),
        None => Ok(()),
    }
}

/// `marta validate`: runs the experiments and prints the table and where it went.
pub fn validate(out: &mut dyn Write, request: &ValidateRequest) -> Result<()> {
    let (target, verdicts) = request.run()?;
    write!(out, "{}", validate::table(&verdicts))?;
    writeln!(out, "written to {}", target.display())?;
    Ok(())
}

/// `marta train`: trains the stage and prints one line about the run.
pub fn train(out: &mut dyn Write, request: &TrainRequest) -> Result<()> {
    let (cfg, o) = request.run()?;
    writeln!(out, "{}", train::describe(cfg.stage, &o))?;
    Ok(())
}

/// `marta render`: renders the world and prints the backend and the pictures.
pub fn render(out: &mut dyn Write, config: &Path, dir: &Path, seed: u64, steps: u32) -> Result<()> {
    let r = render::run(&StageConfig::load(config)?, dir, seed, steps)?;
    writeln!(out, "rendered with {} backend:", r.backend)?;
    files(out, &r.files)
}

/// `marta attention`: runs attention on rendered frames and prints the pictures.
pub fn attention(
    out: &mut dyn Write,
    config: &Path,
    dir: &Path,
    seed: u64,
    steps: u32,
) -> Result<()> {
    let cfg = StageConfig::load(config)?;
    files(out, &attention::run(&cfg, dir, seed, steps)?)
}

/// `marta config check`: prints the file with every value resolved.
pub fn config_check(out: &mut dyn Write, config: &Path) -> Result<()> {
    write!(out, "{}", crate::running::config::check(config)?)?;
    Ok(())
}

/// `marta run FILE|-`: runs the request a parent process wrote for its child.
pub fn run_request(out: &mut dyn Write, path: &Path) -> Result<()> {
    use crate::hosting::child::{Request, RequestFile};
    let file = RequestFile::read(path)?;
    match file.kind.as_str() {
        ActorRequest::KIND => actor(file.request()?),
        ChildRun::KIND => curriculum(out, CurriculumRequest::child(file.request()?)),
        ValidateRequest::KIND => validate(out, &file.request()?),
        kind => Err(InputError(format!(
            "{}: `request = \"{kind}\"`: use actor, curriculum or validate",
            path.display()
        ))
        .into()),
    }
}

/// `marta actor`: runs one actor until its launcher stops it.
pub fn actor(a: ActorRequest) -> Result<()> {
    actor::check_run_id(&a.run)?;
    marta_runtime::supervise::stop_with_launcher()?;
    let args = ActorArgs {
        run: a.run,
        config: StageConfig::load(&a.config)?,
        memory: a.memory,
        checkpoints: a.checkpoints,
    };
    if a.clock == ClockKind::Free {
        let file = a
            .stats
            .ok_or_else(|| InputError("--clock free needs --stats <file>".into()))?;
        let period = Duration::from_micros(a.period_us.max(1));
        let s = actor::run(a.kind, &args, Clock::Free(period), None)?;
        actor::write_stats(&file, &s)?;
    } else {
        actor::run(a.kind, &args, Clock::Lockstep, None)?;
    }
    Ok(())
}

/// `marta free`: checks the timing flags, runs the actors free-running for `seconds`
/// at `period_ms` sped up `speed` times, and prints their tick rates.
pub fn free(
    out: &mut dyn Write,
    config: &Path,
    dir: &Path,
    (seconds, period_ms, speed): (f64, f64, f64),
    transport: Transport,
) -> Result<()> {
    let cfg = StageConfig::load(config)?;
    if !(seconds > 0.0 && seconds < 3600.0 && period_ms > 0.0 && speed > 0.0 && speed.is_finite()) {
        return Err(
            InputError("--seconds, --period-ms and --speed must be positive".into()).into(),
        );
    }
    let period = Duration::from_secs_f64(period_ms / 1000.0 / speed);
    let threads = match transport {
        Transport::Threads => true,
        Transport::Processes => false,
        Transport::Inproc => {
            return Err(
                InputError("free-running needs --transport threads or processes".into()).into(),
            );
        }
    };
    let stats = free::run(&cfg, dir, seconds, period, threads)?;
    writeln!(
        out,
        "free-running {seconds} s, period {:.3} ms ({period_ms} ms / speed {speed}):",
        period.as_secs_f64() * 1000.0
    )?;
    write!(out, "{}", free::table(&stats))?;
    Ok(())
}

/// What `marta bench` measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bench {
    /// Every figure below.
    All,
    /// Rendering.
    Render,
    /// Physics.
    Physics,
    /// Message latency.
    Latency,
    /// The training pipeline on every transport.
    Pipeline,
    /// Recording.
    Record,
    /// The curriculum's wall time with each learner.
    Learners,
    /// Where the time of one 64² step goes.
    Step,
}

impl Bench {
    /// Every choice, by the name `marta bench` takes.
    pub const NAMES: [&'static str; 8] = [
        "all", "render", "physics", "latency", "pipeline", "record", "learners", "step",
    ];
}

impl std::str::FromStr for Bench {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        Ok(match s {
            "all" => Bench::All,
            "render" => Bench::Render,
            "physics" => Bench::Physics,
            "latency" => Bench::Latency,
            "pipeline" => Bench::Pipeline,
            "record" => Bench::Record,
            "learners" => Bench::Learners,
            "step" => Bench::Step,
            _ => {
                return Err(InputError(format!(
                    "`{s}`: use one of {}",
                    Self::NAMES.join(", ")
                )));
            }
        })
    }
}

/// `marta bench`: prints the figures of `what`, each over `batches` timed batches
/// (the median is reported).
pub fn bench(what: Bench, batches: usize) -> Result<()> {
    let wants = |b: Bench| what == Bench::All || what == b;
    if wants(Bench::Render) {
        bench::render(batches)?;
    }
    if wants(Bench::Physics) {
        bench::physics(batches)?;
    }
    if wants(Bench::Latency) {
        bench::latency(2000)?;
    }
    if wants(Bench::Pipeline) {
        bench::pipeline(batches.clamp(1, 5), 10)?;
    }
    if wants(Bench::Record) {
        bench::record(batches.clamp(1, 7), 100)?;
    }
    if wants(Bench::Step) {
        bench::step_profile(10)?;
    }
    if wants(Bench::Learners) {
        bench::learners(batches.clamp(1, 5), 20)?;
    }
    Ok(())
}
