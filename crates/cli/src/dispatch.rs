//! From parsed flags to the library's command: each command's flags become its
//! request, and `marta_experiments::commands::console` does the rest.

use super::*;
use marta_experiments::commands::console::{self, ActorRequest, ReportRequest};
use marta_experiments::commands::curriculum::CurriculumRequest;
use marta_experiments::commands::study::StudyRequest;
use marta_experiments::running::curriculum::Part;
use marta_experiments::running::train::TrainRequest;
use marta_experiments::running::validate::ValidateRequest;

/// Runs the parsed command line, printing to standard output.
pub(super) fn run(cli: Cli) -> Result<()> {
    let out = &mut std::io::stdout();
    let Some(command) = cli.command else {
        return console::curriculum(
            out,
            CurriculumRequest {
                resume: cli.resume,
                force: cli.force,
                ..CurriculumRequest::default()
            },
        );
    };
    match command {
        Command::Curriculum(mut a) => {
            a.set.extend(a.record.overrides()?);
            let request = CurriculumRequest {
                config: a.config,
                set: a.set,
                episodes: a.episodes,
                seed: a.seed,
                seeds: a.seeds,
                out: a.out,
                transport: a.transport,
                resume: a.resume,
                force: a.force,
                part: Part::All,
                batch: a.batch,
            };
            console::curriculum(out, request)
        }
        Command::Validate(a) => {
            let request = ValidateRequest {
                source: a.source,
                experiment: a.experiment,
                scenarios: a.scenarios,
                episodes: a.episodes,
                force: a.force,
            };
            console::validate(out, &request)
        }
        Command::Report(a) => {
            let request = ReportRequest {
                run: a.run,
                recording: a.recording,
                stage: a.stage,
                step: a.step,
                scenarios: a.scenarios,
                validation_episodes: a.validation_episodes,
                results: a.results,
                made_by: a.made_by,
                study: a.study,
            };
            console::report(out, &request)
        }
        Command::Render(a) => console::render(out, &a.config, &a.out, a.seed, a.steps),
        Command::Attention(a) => console::attention(out, &a.config, &a.out, a.seed, a.steps),
        Command::Train(mut a) => {
            a.set.extend(a.record.overrides()?);
            let request = TrainRequest {
                config: a.config,
                set: a.set,
                seed: a.seed,
                episodes: a.episodes,
                from: a.from,
                out: a.out,
                transport: a.transport,
                resume: a.resume,
                force: a.force,
            };
            console::train(out, &request)
        }
        Command::Actor(a) => console::actor(ActorRequest {
            kind: a.kind,
            run: a.run,
            config: a.config,
            memory: a.memory,
            checkpoints: a.checkpoints,
            free: a.clock == ClockArg::Free,
            period_us: a.period_us,
            stats: a.stats,
        }),
        Command::Free(a) => console::free(
            out,
            &a.config,
            &a.out,
            (a.seconds, a.period_ms, a.speed),
            a.transport,
        ),
        Command::Bench(a) => console::bench(a.what, a.batches),
        Command::Claims(a) => console::claims(out, &a.runs),
        Command::Study(a) => {
            let request = StudyRequest {
                config: a.config,
                seeds: a.seeds,
                episodes: a.episodes,
                out: a.out,
                scenarios: a.scenarios,
                resume: a.resume,
                force: a.force,
                batch: a.batch,
            };
            console::study(out, request)
        }
        Command::Replay(a) => console::replay(
            out,
            &a.file,
            a.png.as_deref(),
            a.step,
            a.verify,
            a.memory.as_deref(),
        ),
        Command::Config {
            command: ConfigCommand::Check { config },
        } => console::config_check(out, &config),
    }
}
