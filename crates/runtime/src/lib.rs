//! marta's codelet layer: the fixed-layout messages that actors exchange, the
//! [`Codelet`] interface every actor implements, the actor [`graph`] declared once,
//! and the lockstep driver that runs the codelets with direct calls. With the `ipc`
//! feature, the same graph runs over iceoryx2 ([`ipc`], [`node`], [`supervise`]).

pub mod codelet;
pub mod graph;
pub mod lockstep;
pub mod messages;
pub mod spin;

pub use codelet::{Codelet, CodeletError};
pub use graph::{Actor, GRAPH, Topic};
pub use lockstep::{EpisodeSummary, EpisodeTerms, Lockstep, Mind};
pub use messages::{
    AttentionControl, Body, Command, Frame, Header, Message, MessageError, Phase, Salience, StepLog,
};

#[cfg(feature = "ipc")]
pub mod ipc;
#[cfg(feature = "ipc")]
pub mod node;
#[cfg(feature = "ipc")]
pub mod supervise;
