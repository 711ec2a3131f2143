//! Running: training one stage, the curriculum and its batches, the study's plan and
//! scheduler, the Gym environment, validation and its ground truth, the claims,
//! benchmarks, recordings read back, and every loader of outside input.

pub mod batch;
pub mod bench;
pub mod claims;
pub mod config;
pub mod curriculum;
pub mod env;
pub mod inputs;
pub mod replay;
pub mod study;
pub mod train;
pub mod truth;
pub mod validate;
