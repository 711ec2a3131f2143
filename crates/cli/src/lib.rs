//! `marta`: run Marta's developmental-robotics experiments. The command line as a
//! library, so that the `marta` executable and `python -m marta` are one program.

use clap::builder::{PossibleValuesParser, TypedValueParser as _};
use clap::{Parser, Subcommand};
use marta_app::commands::console::{Bench, ReportRequest};
use marta_app::commands::curriculum::CurriculumRequest;
use marta_app::commands::study::StudyRequest;
use marta_app::hosting::actor::ActorRequest;
use marta_app::hosting::agent::Transport;
use marta_app::running::train::TrainRequest;
use marta_app::running::validate::ValidateRequest;
use marta_app::store::Result;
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
    /// Train the stages a curriculum file declares, with reuse and from scratch (the paper's 1 → 2 → 3 by default; configs/curriculum-4.toml adds our stage 4).
    Curriculum(CurriculumRequest),
    /// Run the validation experiments (the paper's 1A–3B, our 4A–4B) on a trained run or memory file.
    Validate(ValidateRequest),
    /// Write a curriculum run's plots: the results figure and a paper-style panel.
    Report(ReportRequest),
    /// Run the world for some steps and write PNGs of what Marta sees.
    Render(RenderArgs),
    /// Run attention on rendered frames and write PNGs of every map of the last step.
    Attention(AttentionArgs),
    /// Train one stage, in lockstep (every actor its own process by default).
    Train(TrainRequest),
    /// Run one actor of a run (as the launcher of `train --transport processes` does).
    Actor(ActorRequest),
    /// Run the actors free-running for a while and report tick rates and message counts.
    Free(FreeArgs),
    /// Print benchmark figures.
    Bench(BenchArgs),
    /// Measure a curriculum's claims over seeds (the paper's eight, then any it declares); exit 0 only when all hold.
    Claims(ClaimsArgs),
    /// Run the curriculum over seeds for every variant of a study file.
    Study(StudyRequest),
    /// Summarise a recording, export its frames, or verify it against a re-simulation.
    Replay(ReplayArgs),
    /// Run a request that a parent process wrote (a file, or - for standard input).
    Run {
        /// The request file.
        request: PathBuf,
        /// What the child is, for process lists (`ps`); not read otherwise.
        #[arg(long)]
        label: Option<String>,
    },
    /// Configuration files.
    Config {
        #[command(subcommand)]
        command: ConfigCommand,
    },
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
    #[arg(long, default_value = "processes")]
    transport: Transport,
    /// Output folder.
    #[arg(long, default_value = "runs/free")]
    out: PathBuf,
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

#[derive(Subcommand)]
enum ConfigCommand {
    /// Check a configuration file and print it with every value resolved.
    Check {
        /// The file.
        config: PathBuf,
    },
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
            eprintln!("error: {}", e.report());
            e.exit_code()
        }
    }
}
