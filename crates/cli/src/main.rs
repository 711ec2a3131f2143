//! `marta`: run Marta's developmental-robotics experiments.

use anyhow::Result;
use clap::{Parser, Subcommand};
use marta_cli::actors::{self, ActorArgs, ActorKind};
use marta_cli::config::StageConfig;
use marta_cli::train::Transport;
use marta_cli::{attention_view, bench, exit_code, launcher, render, train};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "marta",
    version,
    about = "Marta: incremental sensorimotor learning through Piaget's first substages"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
        /// How the actors talk: direct calls, threads or processes over iceoryx2.
        #[arg(long, value_enum, default_value = "inproc")]
        transport: Transport,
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

#[derive(Subcommand)]
enum ConfigCommand {
    /// Check a configuration file and print it with every value resolved.
    Check {
        /// The file.
        config: PathBuf,
    },
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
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
        } => {
            actors::check_run_id(&run)?;
            let cfg = StageConfig::load(&config)?;
            actors::run(
                kind,
                &ActorArgs {
                    run,
                    config: cfg,
                    memory,
                    checkpoint,
                },
                None,
            )?;
        }
        Command::Train {
            config,
            from,
            seed,
            episodes,
            out,
            transport,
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
                Transport::Inproc => train::run(&cfg, &out, from.as_deref())?,
                t => launcher::run(&cfg, &out, from.as_deref(), t, None)?,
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
