//! The store: what every layer above reads and writes: the stage configuration, run
//! folders and their locks, the metrics file and checkpoints, files written
//! atomically, bootstrap statistics, the interrupt flag, progress bars and the errors
//! with their exit codes.

pub mod bootstrap;
pub mod config;
mod error;
mod file;
pub mod folder;
pub mod interrupt;
pub mod metrics;
pub mod profile;
pub mod progress;
pub mod run;

pub use error::{AppError, Context, InputError, IoContext, Report, Result};
pub use file::write_atomic;
