//! marta's codelet layer: the fixed-layout messages that actors exchange, the
//! [`Codelet`] interface every actor implements, and the lockstep driver that runs
//! them with direct calls. (The iceoryx2 transports build on the same two pieces.)

pub mod codelet;
pub mod lockstep;
pub mod messages;

pub use codelet::{Codelet, CodeletError};
pub use lockstep::{EpisodeSummary, Lockstep};
pub use messages::{
    AttentionControl, Command, Frame, Header, Message, MessageError, Salience, StepLog,
};

#[cfg(feature = "ipc")]
pub mod ipc;
