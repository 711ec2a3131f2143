//! Commands: each of `marta`'s commands whole, as the command line and Python call
//! them: it runs (training, curricula, studies), then writes the figures and pages
//! that the layers below draw.

pub mod console;
pub mod curriculum;
pub mod study;
