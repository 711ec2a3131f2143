//! Hosting: the processes and threads a run lives in: the launcher and its
//! supervision, one actor per process, free-running, the recorder sink, the actors'
//! registry, and what every transport shares.

pub mod actor;
pub mod agent;
pub mod child;
pub mod episodes;
pub mod free;
pub mod launcher;
pub mod record;
pub mod registry;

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
pub fn marta_program() -> std::io::Result<(std::path::PathBuf, Vec<std::ffi::OsString>)> {
    if let Some(set) = MARTA_COMMAND.get() {
        return Ok(set.clone());
    }
    Ok((std::env::current_exe()?, Vec::new()))
}
