//! The store: what every layer above reads and writes: the stage configuration, run
//! folders and their locks, the metrics file and checkpoints, files written
//! atomically, bootstrap statistics, the interrupt flag, progress bars and the errors
//! with their exit codes.

pub mod bootstrap;
pub mod config;
mod error;
pub mod folder;
pub mod interrupt;
pub mod metrics;
pub mod profile;
pub mod progress;
pub mod run;

pub use error::{AppError, Context, InputError, IoContext, Report, Result};
/// Files written whole, as every crate writes them.
pub use marta_runtime::file::write_atomic;
