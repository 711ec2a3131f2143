//! `marta`: run Marta's developmental-robotics experiments.

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(marta_cli::main_with(std::env::args_os()))
}
