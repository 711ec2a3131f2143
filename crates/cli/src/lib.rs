//! `marta`: run Marta's developmental-robotics experiments. The command line as a
//! library, so that the `marta` executable and `python -m marta` are one program.

use anyhow::Result;
use clap::builder::{PossibleValuesParser, TypedValueParser as _};
use clap::{Parser, Subcommand};
use marta_experiments::commands::console::Bench;
use marta_experiments::hosting::agent::Transport;
use marta_experiments::running::{curriculum, study, validate};
use marta_experiments::store::config::Override;
use marta_experiments::store::{InputError, exit_code};
use marta_runtime::graph::Actor;
use marta_vocab::Stage;
use std::io::IsTerminal;
use std::path::PathBuf;

mod dispatch;

#[derive(Parser)]
#[command(
    name = "marta",
    version,
    about = "Marta: incremental sensorimotor learning through Piaget's first substages"
)]
struct Cli {
    /// Without a command, runs the default curriculum (configs/curriculum.toml).
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a command: continue the default curriculum in runs/curriculum.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Without a command: run it again, moving the old run to runs/curriculum.old-<time>.
    #[arg(long)]
    force: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Train stage 1 → 2 → 3 with reuse, and stages 2 and 3 from scratch.
    Curriculum(CurriculumArgs),
    /// Run the paper's validation experiments on a trained run or memory file.
    Validate(ValidateArgs),
    /// Write a curriculum run's plots: the results figure and a paper-style panel.
    Report(ReportArgs),
    /// Run the world for some steps and write PNGs of what Marta sees.
    Render(RenderArgs),
    /// Run attention on rendered frames and write PNGs of every map of the last step.
    Attention(AttentionArgs),
    /// Train one stage, in lockstep (every actor its own process by default).
    Train(TrainArgs),
    /// Run one actor of a run (the launcher of `train --transport processes` starts these).
    Actor(ActorCmd),
    /// Run the actors free-running for a while and report tick rates and message counts.
    Free(FreeArgs),
    /// Print benchmark figures.
    Bench(BenchArgs),
    /// Measure the paper's eight claims over seeds; exit 0 only when all hold.
    Claims(ClaimsArgs),
    /// Run the curriculum over seeds for every variant of a study file.
    Study(StudyArgs),
    /// Summarise a recording, export its frames, or verify it against a re-simulation.
    Replay(ReplayArgs),
    /// Configuration files.
    Config {
        #[command(subcommand)]
        command: ConfigCommand,
    },
}

#[derive(clap::Args)]
struct CurriculumArgs {
    /// The curriculum file.
    #[arg(default_value = curriculum::DEFAULT_FILE)]
    config: PathBuf,
    /// Override every stage's episodes.
    #[arg(long)]
    episodes: Option<u32>,
    /// Override the run folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override every stage's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Run this many seeds (seed, seed + 1, …) in parallel processes, into
    /// `<out>/seed-<k>/`, and summarise them together.
    #[arg(long, default_value_t = 1)]
    seeds: u32,
    /// Continue a stopped curriculum in its run folder (completed stages are kept).
    #[arg(long)]
    resume: bool,
    /// Replace what the output folder holds, after moving it to `<folder>.old-<time>`.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Change a key of the stage files: `section.key=value` in every stage,
    /// `stage<k>.section.key=value` in one (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse)]
    set: Vec<Override>,
    /// Override the curriculum's transport.
    #[arg(long, value_parser = parse_transport)]
    transport: Option<Transport>,
    /// Train the seeds' runs in this process, this many worlds stepped together
    /// (with --seeds; the files are those of separate runs).
    #[arg(long, default_value_t = 1)]
    batch: u32,
    #[command(flatten)]
    record: RecordFlags,
}

/// What to record and serve live; each flag is a `record.` key of the stage files.
#[derive(clap::Args, Clone, Default)]
struct RecordFlags {
    /// Episodes to record into `<run>/recordings/`: none, all, last, last:K, every:N
    /// or a list like 1,50,200 (default: the last of each stage).
    #[arg(long, value_name = "EPISODES")]
    record: Option<String>,
    /// When the recorder falls behind, drop steps and count them instead of waiting.
    #[arg(long)]
    record_lossy: bool,
    /// Serve the channels live over the Foxglove WebSocket protocol, on loopback
    /// unless an address says otherwise.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    live: Option<String>,
}

impl RecordFlags {
    /// The flags as overrides of the stage files.
    fn overrides(&self) -> Result<Vec<Override>> {
        let o = marta_experiments::hosting::record::overrides(
            self.record.as_deref(),
            self.record_lossy,
            self.live.as_deref(),
        );
        Ok(o.map_err(InputError)?)
    }
}

#[derive(clap::Args)]
struct ReplayArgs {
    /// A recording, `<run>/recordings/stage<N>-ep<k>.mcap`.
    file: PathBuf,
    /// Write the frames, maps and panel of one step as PNGs into this folder.
    #[arg(long, value_name = "DIR")]
    png: Option<PathBuf>,
    /// The step for --png (default: the last).
    #[arg(long)]
    step: Option<u32>,
    /// Re-simulate the episode from the seed and memory in the file and check that
    /// every recorded step matches bit for bit.
    #[arg(long)]
    verify: bool,
    /// With --verify: start from this memory file instead of the recorded one.
    #[arg(long)]
    memory: Option<PathBuf>,
}

#[derive(clap::Args)]
struct ValidateArgs {
    /// A run folder (a curriculum's or a stage's) or a procedural-memory file.
    source: PathBuf,
    /// Which experiment: 1A … 3B, or all.
    #[arg(long, default_value = "all")]
    experiment: String,
    /// The scenario folder.
    #[arg(long, default_value = validate::SCENARIOS)]
    scenarios: PathBuf,
    /// Override the episodes per experiment (100 in the paper).
    #[arg(long)]
    episodes: Option<u32>,
    /// Replace an existing validation.md (the old one is kept as `.old-<time>`).
    #[arg(long)]
    force: bool,
}

#[derive(clap::Args)]
struct ReportArgs {
    /// The curriculum run folder.
    #[arg(required_unless_present = "recording")]
    run: Option<PathBuf>,
    /// Draw the panel from this recording instead (at --step, or its last step),
    /// into `<recording>.panel.png`.
    #[arg(long, conflicts_with = "run")]
    recording: Option<PathBuf>,
    /// The stage of the panel.
    #[arg(long, default_value = "3", value_parser = parse_stage)]
    stage: Stage,
    /// The step of the panel (default 60; for a recording, its last step).
    #[arg(long)]
    step: Option<u32>,
    /// Scenario folder for the validation table, written when the run has none yet.
    #[arg(long, default_value = validate::SCENARIOS)]
    scenarios: PathBuf,
    /// Episodes per validation experiment, when the table is written here.
    #[arg(long)]
    validation_episodes: Option<u32>,
    /// Also write the results page (for example docs/results.md) from the run.
    #[arg(long)]
    results: Option<PathBuf>,
    /// The command that made the run, for the results page.
    #[arg(long, default_value = "cargo run --release")]
    made_by: String,
    /// A finished study folder to add to the results page, with the rule for defaults.
    #[arg(long)]
    study: Option<PathBuf>,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Stage configuration file, e.g. configs/stage1.toml.
    config: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "out/render")]
    out: PathBuf,
    /// Episode seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Agent steps to run before the picture (the overview shows the Pioneer's path).
    #[arg(long, default_value_t = 150)]
    steps: u32,
}

#[derive(clap::Args)]
struct AttentionArgs {
    /// Stage configuration file, e.g. configs/stage3.toml.
    config: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "out/attention")]
    out: PathBuf,
    /// Episode seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Steps of world and attention before the picture.
    #[arg(long, default_value_t = 30)]
    steps: u32,
}

#[derive(clap::Args)]
struct TrainArgs {
    /// Stage configuration file, e.g. configs/stage1.toml.
    config: PathBuf,
    /// Start from this procedural-memory file (a previous stage's) instead of scratch.
    #[arg(long)]
    from: Option<PathBuf>,
    /// Override `training.seed`.
    #[arg(long)]
    seed: Option<u64>,
    /// Override `training.episodes`.
    #[arg(long)]
    episodes: Option<u32>,
    /// Run folder.
    #[arg(long, default_value = "runs/train")]
    out: PathBuf,
    /// How the actors talk: processes or threads over iceoryx2, or inproc (direct
    /// calls).
    #[arg(long, default_value = "processes", value_parser = parse_transport)]
    transport: Transport,
    /// Continue the run in --out (stopped by Ctrl-C or a crash) from its checkpoint.
    #[arg(long)]
    resume: bool,
    /// Replace what the output folder holds, after moving it to `<folder>.old-<time>`.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Change a key of the stage file, `section.key=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse)]
    set: Vec<Override>,
    #[command(flatten)]
    record: RecordFlags,
}

#[derive(clap::Args)]
struct ActorCmd {
    /// Which actor: sim, attention, cognition or recorder.
    #[arg(value_parser = parse_actor)]
    kind: Actor,
    /// The run id that names the services.
    #[arg(long)]
    run: String,
    /// Stage configuration file.
    #[arg(long)]
    config: PathBuf,
    /// Cognition: start from this procedural memory.
    #[arg(long)]
    memory: Option<PathBuf>,
    /// Cognition: the folder of the checkpoints written at every episode end.
    #[arg(long)]
    checkpoints: Option<PathBuf>,
    /// Lockstep (wait for every input) or free-running (tick at a period).
    #[arg(long, value_enum, default_value = "lockstep")]
    clock: ClockArg,
    /// Free-running: the tick period, µs.
    #[arg(long, default_value_t = 200_000)]
    period_us: u64,
    /// Free-running: where to write the actor's tick and message counts.
    #[arg(long)]
    stats: Option<PathBuf>,
}

#[derive(clap::Args)]
struct FreeArgs {
    /// Stage configuration file.
    config: PathBuf,
    /// How long to run, seconds.
    #[arg(long, default_value_t = 3.0)]
    seconds: f64,
    /// Tick period of every actor, ms (CST codelets ran every 200 ms).
    #[arg(long, default_value_t = 200.0)]
    period_ms: f64,
    /// Run this many times faster than real time.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Threads or processes over iceoryx2.
    #[arg(long, default_value = "processes", value_parser = parse_transport)]
    transport: Transport,
    /// Output folder.
    #[arg(long, default_value = "runs/free")]
    out: PathBuf,
}

#[derive(clap::Args)]
struct StudyArgs {
    /// The study file.
    #[arg(default_value = study::DEFAULT_FILE)]
    config: PathBuf,
    /// Override the seeds per variant.
    #[arg(long)]
    seeds: Option<u32>,
    /// Override the episodes per stage.
    #[arg(long)]
    episodes: Option<u32>,
    /// Override the study folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The validation scenarios.
    #[arg(long, default_value = validate::SCENARIOS)]
    scenarios: PathBuf,
    /// Continue a stopped study in its folder.
    #[arg(long)]
    resume: bool,
    /// Replace what the output folder holds, after moving it to `<folder>.old-<time>`.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Train the curricula in this process, this many worlds stepped together (the
    /// files are those of separate runs).
    #[arg(long, default_value_t = 1)]
    batch: u32,
}

#[derive(clap::Args)]
struct ClaimsArgs {
    /// Curriculum run folders, one per seed (a folder of `seed-*` runs counts as all).
    #[arg(required = true)]
    runs: Vec<PathBuf>,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// What to measure.
    #[arg(default_value = "all", value_parser = PossibleValuesParser::new(Bench::NAMES).try_map(|s| s.parse::<Bench>()))]
    what: Bench,
    /// Number of timed batches (the median is reported).
    #[arg(long, default_value_t = 7)]
    batches: usize,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ClockArg {
    Lockstep,
    Free,
}

#[derive(Subcommand)]
enum ConfigCommand {
    /// Check a configuration file and print it with every value resolved.
    Check {
        /// The file.
        config: PathBuf,
    },
}

fn parse_transport(s: &str) -> Result<Transport, String> {
    s.parse().map_err(|e: InputError| e.0)
}

fn parse_actor(s: &str) -> Result<Actor, String> {
    Actor::from_name(s)
        .filter(|a| *a != Actor::Launcher)
        .ok_or_else(|| format!("`{s}`: use sim, attention, cognition or recorder"))
}

fn parse_stage(s: &str) -> Result<Stage, String> {
    s.parse::<u8>()
        .ok()
        .and_then(|n| Stage::try_from(n).ok())
        .ok_or_else(|| format!("`{s}`: use 1, 2 or 3"))
}

/// Runs the command line on `args` (the program name first): parses them, runs the
/// command, prints an error, and returns the exit code.
pub fn main_with<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    marta_sim::prepare_headless_process();
    // A second call in one process (Python) keeps the first subscriber.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,wgpu=warn,naga=warn")),
        )
        .with_writer(std::io::stderr)
        // Colour codes only on a terminal, never in a log file or a pipe.
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match dispatch::run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e:#}");
            exit_code(&e)
        }
    }
}
