//! Holds no code: its manifest (written by cargo-hakari) turns on one set of
//! dependency features for every build, so nothing is compiled twice.
