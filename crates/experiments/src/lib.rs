//! marta's experiments as a library: stage configurations, run folders, metrics and
//! checkpoints, training on every transport, the curriculum, validation, reports and
//! benchmarks. The command line and the Python module only parse arguments and call
//! these.

pub mod actors;
pub mod attention_view;
pub mod batch;
pub mod bench;
pub mod bootstrap;
pub mod claims;
pub mod config;
pub mod curriculum;
pub mod env;
pub mod folder;
pub mod free;
pub mod inputs;
pub mod interrupt;
pub mod launcher;
pub mod metrics;
pub mod progress;
pub mod record;
pub mod render;
pub mod replay;
pub mod report;
pub mod results;
pub mod run;
pub mod study;
pub mod train;
pub mod validate;
pub mod viz;

/// The program (and its first arguments) that runs the `marta` command line in a
/// child process, when it is not this executable (Python sets `python -m marta`).
static MARTA_COMMAND: std::sync::OnceLock<(std::path::PathBuf, Vec<std::ffi::OsString>)> =
    std::sync::OnceLock::new();

/// Sets how child runs start the `marta` command line; the first setting stays.
pub fn set_marta_command(program: std::path::PathBuf, args: Vec<std::ffi::OsString>) {
    let _ = MARTA_COMMAND.set((program, args));
}

/// The program and first arguments that run the `marta` command line (for child runs
/// and actors): this same executable, or what [`set_marta_command`] set.
pub fn marta_program() -> anyhow::Result<(std::path::PathBuf, Vec<std::ffi::OsString>)> {
    use anyhow::Context as _;
    if let Some(set) = MARTA_COMMAND.get() {
        return Ok(set.clone());
    }
    let exe = std::env::current_exe().context("cannot find the marta executable")?;
    Ok((exe, Vec::new()))
}

/// A command that runs the `marta` command line, from [`marta_program`].
pub fn marta_process() -> anyhow::Result<std::process::Command> {
    let (program, args) = marta_program()?;
    let mut c = std::process::Command::new(program);
    c.args(args);
    Ok(c)
}

/// Bad input from the user (a path, a flag value): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// A run stopped by Ctrl-C or SIGTERM: exit code 130.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Interrupted(pub String);

/// The process exit code for an error: 2 for bad input, 130 for an interrupted run,
/// 1 for anything else.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    if err.chain().any(|e| e.is::<Interrupted>()) {
        return 130;
    }
    let bad_input = err.chain().any(|e| {
        e.is::<config::ConfigError>()
            || e.is::<marta_attention::AttentionConfigError>()
            || e.is::<InputError>()
            || e.is::<marta_cognition::CognitionConfigError>()
            || e.is::<marta_sim::IdentityError>()
            || matches!(
                e.downcast_ref::<marta_sim::RenderError>(),
                Some(marta_sim::RenderError::BadBackendEnv(_))
            )
    });
    if bad_input { 2 } else { 1 }
}
