//! From parsed flags to the library's command: most commands' flags are their
//! request already, and `marta_app::commands::console` does the rest.

use super::*;
use marta_app::commands::console;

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
        Command::Curriculum(request) => console::curriculum(out, request),
        Command::Validate(request) => console::validate(out, &request),
        Command::Report(request) => console::report(out, &request),
        Command::Render(a) => console::render(out, &a.config, &a.out, a.seed, a.steps),
        Command::Attention(a) => console::attention(out, &a.config, &a.out, a.seed, a.steps),
        Command::Train(request) => console::train(out, &request),
        Command::Actor(request) => console::actor(request),
        Command::Free(a) => console::free(
            out,
            &a.config,
            &a.out,
            (a.seconds, a.period_ms, a.speed),
            a.transport,
        ),
        Command::Bench(a) => console::bench(a.what, a.batches),
        Command::Claims(a) => console::claims(out, &a.runs),
        Command::Study(request) => console::study(out, request),
        Command::Replay(a) => console::replay(
            out,
            &a.file,
            a.png.as_deref(),
            a.step,
            a.verify,
            a.memory.as_deref(),
        ),
        Command::Run { request, .. } => console::run_request(out, &request),
        Command::Config {
            command: ConfigCommand::Check { config },
        } => console::config_check(out, &config),
    }
}
