//! `marta study`: the curriculum over S seeds for each variant of the readings the
//! paper leaves open, each variant a list of config overrides. Every curriculum runs
//! as its own process, a few at a time, into `<out>/<variant>/seed-<k>/`; validation
//! runs on the first seeds of each variant. `study.md` tabulates the claims and the
//! validation verdicts per variant, and `study.png` compares the steps per episode.
//! A stopped study continues where it was: finished runs are kept, started ones resume.
//!
//! This module holds the study file and the scheduler of its jobs; the page and figure are `presenting::study`'s, the whole command
//! `commands::study`'s.

/// The study file `marta study` runs by default.
pub const DEFAULT_FILE: &str = "configs/study.toml";

mod config;
pub mod schedule;

pub use config::*;
