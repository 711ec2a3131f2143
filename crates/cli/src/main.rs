//! `marta`: run Marta's developmental-robotics experiments.

use anyhow::Result;
use clap::{Parser, Subcommand};
use marta_cli::actors::{self, ActorArgs, ActorKind};
use marta_cli::config::StageConfig;
use marta_cli::train::Transport;
use marta_cli::{attention_view, bench, exit_code, launcher, render, train};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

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
}

#[derive(Subcommand)]
enum Command {
    /// Train stage 1 → 2 → 3 with reuse, and stages 2 and 3 from scratch.
    Curriculum {
        /// The curriculum file.
        #[arg(default_value = "configs/curriculum.toml")]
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
    },
    /// Run the paper's validation experiments on a trained run or memory file.
    Validate {
        /// A run folder (a curriculum's or a stage's) or a procedural-memory file.
        source: PathBuf,
        /// Which experiment: 1A … 3B, or all.
        #[arg(long, default_value = "all")]
        experiment: String,
        /// The scenario folder.
        #[arg(long, default_value = "configs/validate")]
        scenarios: PathBuf,
        /// Override the episodes per experiment (100 in the paper).
        #[arg(long)]
        episodes: Option<u32>,
    },
    /// Write a curriculum run's plots: the results figure and a paper-style panel.
    Report {
        /// The curriculum run folder.
        run: PathBuf,
        /// The stage of the panel.
        #[arg(long, default_value_t = 3)]
        stage: u8,
        /// The step of the panel.
        #[arg(long, default_value_t = 60)]
        step: u32,
        /// Scenario folder for the validation table, written when the run has none yet.
        #[arg(long, default_value = "configs/validate")]
        scenarios: PathBuf,
        /// Episodes per validation experiment, when the table is written here.
        #[arg(long)]
        validation_episodes: Option<u32>,
    },
    /// Run the world for some steps and write PNGs of what Marta sees.
    Render {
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
    },
    /// Run attention on rendered frames and write PNGs of every map of the last step.
    Attention {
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
    },
    /// Train one stage (lockstep, in one process).
    Train {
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
        /// How the actors talk: processes or threads over iceoryx2, or direct calls.
        #[arg(long, value_enum, default_value = "processes")]
        transport: Transport,
        /// Continue the run in --out (stopped by Ctrl-C or a crash) from its checkpoint.
        #[arg(long)]
        resume: bool,
    },
    /// Run one actor of a run (the launcher of `train --transport processes` starts these).
    Actor {
        /// Which actor.
        #[arg(value_enum)]
        kind: ActorKind,
        /// The run id that names the services.
        #[arg(long)]
        run: String,
        /// Stage configuration file.
        #[arg(long)]
        config: PathBuf,
        /// Cognition: start from this procedural memory.
        #[arg(long)]
        memory: Option<PathBuf>,
        /// Cognition: the checkpoint written at every episode end.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Lockstep (wait for every input) or free-running (tick at a period).
        #[arg(long, value_enum, default_value = "lockstep")]
        clock: Clock,
        /// Free-running: the tick period, µs.
        #[arg(long, default_value_t = 200_000)]
        period_us: u64,
        /// Free-running: where to write the actor's tick and message counts.
        #[arg(long)]
        stats: Option<PathBuf>,
    },
    /// Run the actors free-running for a while and report tick rates and message counts.
    Free {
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
        #[arg(long, value_enum, default_value = "processes")]
        transport: Transport,
        /// Output folder.
        #[arg(long, default_value = "runs/free")]
        out: PathBuf,
    },
    /// Print benchmark figures.
    Bench {
        /// What to measure.
        #[arg(value_enum, default_value = "all")]
        what: BenchWhat,
        /// Number of timed batches (the median is reported).
        #[arg(long, default_value_t = 7)]
        batches: usize,
    },
    /// Configuration files.
    Config {
        #[command(subcommand)]
        command: ConfigCommand,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BenchWhat {
    All,
    Render,
    Physics,
    Latency,
    Transports,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Clock {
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

fn run(cli: Cli) -> Result<()> {
    let command = cli.command.unwrap_or(Command::Curriculum {
        config: "configs/curriculum.toml".into(),
        episodes: None,
        out: None,
        seed: None,
        seeds: 1,
        resume: false,
    });
    match command {
        Command::Report {
            run,
            stage,
            step,
            scenarios,
            validation_episodes,
        } => {
            let fig = marta_cli::report::results_figure(&run)?;
            println!("  {}", fig.display());
            let table = run.join("validation.md");
            if !table.exists() {
                let first = marta_cli::report::seed_runs(&run).remove(0);
                let verdicts =
                    marta_cli::validate::run(&first, &scenarios, "all", validation_episodes)?;
                marta_cli::validate::write_table(&table, &verdicts)?;
            }
            println!("  {}", table.display());
            let dir = match stage {
                1 => "stage1",
                2 => "reuse-stage2",
                _ => "reuse-stage3",
            };
            let first = marta_cli::report::seed_runs(&run).remove(0);
            let cfg = StageConfig::load(&first.join(dir).join("config.toml"))?;
            println!(
                "  {}",
                marta_cli::report::panel(&run, &cfg, step)?.display()
            );
        }
        Command::Validate {
            source,
            experiment,
            scenarios,
            episodes,
        } => {
            let verdicts = marta_cli::validate::run(&source, &scenarios, &experiment, episodes)?;
            let table = marta_cli::validate::table(&verdicts);
            print!("{table}");
            let target = if source.is_dir() {
                source.join("validation.md")
            } else {
                source.with_extension("validation.md")
            };
            marta_cli::validate::write_table(&target, &verdicts)?;
            println!("written to {}", target.display());
        }
        Command::Curriculum {
            config,
            episodes,
            out,
            seed,
            seeds,
            resume,
        } => {
            let (mut cfg, mut stages) = marta_cli::curriculum::CurriculumConfig::load(&config)?;
            for s in &mut stages {
                if let Some(e) = episodes {
                    s.training.episodes = e;
                }
                if let Some(k) = seed {
                    s.training.seed = k;
                }
            }
            if let Some(o) = out {
                cfg.out = o;
            }
            if seeds > 1 {
                if !(2..=64).contains(&seeds) {
                    return Err(
                        marta_cli::InputError(format!("--seeds {seeds}: use 1 to 64")).into(),
                    );
                }
                let first = stages[0].training.seed;
                let text = marta_cli::curriculum::run_seeds(
                    &config, &cfg.out, first, seeds, episodes, resume,
                )?;
                print!("{text}");
            } else {
                let (results, seconds) = marta_cli::curriculum::run(&cfg, &stages, resume)?;
                print!("{}", marta_cli::curriculum::summary(&results, seconds));
            }
            println!("run folder: {}", cfg.out.display());
        }
        Command::Render {
            config,
            out,
            seed,
            steps,
        } => {
            let cfg = StageConfig::load(&config)?;
            let r = render::run(&cfg, &out, seed, steps)?;
            println!("rendered with {} backend:", r.backend);
            for f in r.files {
                println!("  {}", f.display());
            }
        }
        Command::Attention {
            config,
            out,
            seed,
            steps,
        } => {
            let cfg = StageConfig::load(&config)?;
            for f in attention_view::run(&cfg, &out, seed, steps)? {
                println!("  {}", f.display());
            }
        }
        Command::Actor {
            kind,
            run,
            config,
            memory,
            checkpoint,
            clock,
            period_us,
            stats,
        } => {
            actors::check_run_id(&run)?;
            let cfg = StageConfig::load(&config)?;
            let args = ActorArgs {
                run,
                config: cfg,
                memory,
                checkpoint,
            };
            match clock {
                Clock::Lockstep => actors::run(kind, &args, None)?,
                Clock::Free => {
                    let stats = stats.ok_or_else(|| {
                        marta_cli::InputError("--clock free needs --stats <file>".into())
                    })?;
                    marta_cli::free::run_actor(
                        kind,
                        &args,
                        Duration::from_micros(period_us.max(1)),
                        &stats,
                        None,
                    )?
                }
            }
        }
        Command::Free {
            config,
            seconds,
            period_ms,
            speed,
            transport,
            out,
        } => {
            let cfg = StageConfig::load(&config)?;
            if !(seconds > 0.0
                && seconds < 3600.0
                && period_ms > 0.0
                && speed > 0.0
                && speed.is_finite())
            {
                return Err(marta_cli::InputError(
                    "--seconds, --period-ms and --speed must be positive".into(),
                )
                .into());
            }
            let period = Duration::from_secs_f64(period_ms / 1000.0 / speed);
            let threads = match transport {
                Transport::Threads => true,
                Transport::Processes => false,
                Transport::Inproc => {
                    return Err(marta_cli::InputError(
                        "free-running needs --transport threads or processes".into(),
                    )
                    .into());
                }
            };
            let stats = marta_cli::free::run(&cfg, &out, seconds, period, threads)?;
            println!(
                "free-running {seconds} s, period {:.3} ms ({period_ms} ms / speed {speed}):",
                period.as_secs_f64() * 1000.0
            );
            println!(
                "{:<10} {:>9} {:>10} {:>10} {:>8} {:>8} {:>9}",
                "actor", "ticks/s", "processed", "stale", "dropped", "episodes", "ticks"
            );
            for (kind, s) in stats {
                println!(
                    "{:<10} {:>9.1} {:>10} {:>10} {:>8} {:>8} {:>9}",
                    kind.name(),
                    s.ticks as f64 / s.seconds.max(1e-9),
                    s.processed,
                    s.stale,
                    s.dropped,
                    s.episodes,
                    s.ticks
                );
            }
        }
        Command::Train {
            config,
            from,
            seed,
            episodes,
            out,
            transport,
            resume,
        } => {
            let mut cfg = StageConfig::load(&config)?;
            if let Some(s) = seed {
                cfg.training.seed = s;
            }
            if let Some(e) = episodes {
                cfg.training.episodes = e;
            }
            cfg.validate()
                .map_err(|e| marta_cli::InputError(format!("{}: {e}", config.display())))?;
            let o = match transport {
                Transport::Inproc => train::run_resumable(&cfg, &out, from.as_deref(), resume)?,
                t => launcher::run_resumable(&cfg, &out, from.as_deref(), t, None, resume)?,
            };
            let last: Vec<_> = o.episodes.iter().rev().take(20).collect();
            let mean = |f: &dyn Fn(&&marta_runtime::EpisodeSummary) -> f64| {
                last.iter().map(f).sum::<f64>() / last.len().max(1) as f64
            };
            println!(
                "stage {}: {} episodes, last {} mean reward {:.1}, mean steps {:.1}; {:.0} steps/s; memory {}",
                cfg.stage,
                o.episodes.len(),
                last.len(),
                mean(&|s| f64::from(s.reward)),
                mean(&|s| f64::from(s.steps)),
                o.steps_per_second,
                o.memory.display()
            );
        }
        Command::Bench { what, batches } => {
            if matches!(what, BenchWhat::All | BenchWhat::Render) {
                bench::render(batches)?;
            }
            if matches!(what, BenchWhat::All | BenchWhat::Physics) {
                bench::physics(batches)?;
            }
            if matches!(what, BenchWhat::All | BenchWhat::Latency) {
                bench::latency(2000)?;
            }
            if matches!(what, BenchWhat::All | BenchWhat::Transports) {
                bench::transports(batches.clamp(1, 5), 10)?;
            }
        }
        Command::Config {
            command: ConfigCommand::Check { config },
        } => {
            let cfg = StageConfig::load(&config)?;
            println!("# {}: valid", config.display());
            print!("{}", toml::to_string_pretty(&cfg)?);
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,wgpu=warn,naga=warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(exit_code(&e))
        }
    }
}
