//! Presenting: pictures and pages for people: the report's figures and panel, the
//! study's page and figure, the results page, pictures of a recording's step, of
//! attention's maps and of the rendered world.

pub mod attention;
pub mod learners;
pub mod marked;
pub mod mechanics;
pub mod render;
pub mod replay;
pub mod report;
pub mod results;
pub mod stage4;
pub mod study;
pub mod viz;
