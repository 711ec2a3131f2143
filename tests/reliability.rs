//! Reliability in one test binary (so the suite links once, not three times): hostile
//! inputs and shared folders, the fuzz corpus on stable, and the soak (`make soak`).

#![allow(clippy::unwrap_used)]

#[path = "fuzz_corpus.rs"]
mod fuzz_corpus;
#[path = "hostile.rs"]
mod hostile;
#[path = "soak.rs"]
mod soak;
