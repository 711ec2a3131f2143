//! marta's codelet layer: the fixed-layout messages that actors exchange, the
//! [`Codelet`] interface every actor implements, the actor [`graph`] and the ring's
//! [`topics`], each declared once, and the [`ring`]: the one place that composes the
//! actors' steps, run by direct calls here and, with the `ipc` feature, by the
//! iceoryx2 nodes ([`ipc`], [`node`], [`supervise`]). Beside them, [`file`]: how every crate above writes a file whole.

pub mod codelet;
pub mod file;
pub mod graph;
pub mod messages;
pub mod ring;
pub mod spin;
pub mod summary;
pub mod topics;

pub use codelet::{AttentionActor, Codelet, CodeletError, CognitionActor, SimActor};
pub use graph::{Actor, GRAPH, Topic};
pub use messages::{
    AttentionControl, Body, Command, Frame, Header, Message, MessageError, Phase, Salience, StepLog,
};
pub use ring::{Ring, Slots, Step, StepError, StepSink};
pub use summary::{EpisodeSummary, EpisodeTerms};

#[cfg(feature = "ipc")]
pub mod carry;
#[cfg(feature = "ipc")]
pub mod ipc;
#[cfg(feature = "ipc")]
pub mod node;
#[cfg(feature = "ipc")]
pub mod supervise;
