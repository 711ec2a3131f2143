//! The marta application: stage configurations, run folders, metrics and
//! checkpoints, training on every transport, the curriculum, validation, reports and
//! benchmarks. The command line and the Python module only parse arguments and call
//! these.
//!
//! The modules stand in five layers, each importing only those below it (the test
//! `tests/layers.rs` checks it): [`store`] (files, folders, configs, metrics),
//! [`hosting`] (the processes a run lives in), [`running`] (training, curricula,
//! studies, validation, claims), [`presenting`] (figures, reports, pages) and
//! [`commands`] (each command whole: it runs, then writes its figures and pages).

pub mod commands;
pub mod hosting;
pub mod presenting;
pub mod running;
pub mod store;
