//! The messages codelets exchange: fixed-layout (`#[repr(C)]`, no padding, no
//! pointers) so they can live in shared memory, sized for the largest stage (256²).
//! Every message starts with a [`Header`] whose version and size are checked on
//! receipt. Domain codes (stage, emphasis, region, choice, episode end, action) travel
//! as `u32` and are read back through `TryFrom`, so a bad code is an error.
//!
//! The messages live by family, one module each: what the sim sensed ([`Frame`],
//! [`Body`]), attention's [`Salience`], the controls cognition sends ([`Command`],
//! [`AttentionControl`]), its [`StepLog`], and the actors' lifecycle ([`Hello`],
//! [`Settled`]).

use crate::graph::Topic;
use bytemuck::{Pod, Zeroable};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

/// The message layout version; bump it whenever a message changes.
pub const MESSAGE_VERSION: u32 = 4;
/// The largest image side.
pub const MAX_SIDE: usize = 256;
/// The largest number of pixels.
pub const MAX_PIXELS: usize = MAX_SIDE * MAX_SIDE;
pub use marta_vocab::MAX_ACTIONS;
pub use marta_vocab::grid::CELLS;

/// A message that was not what this build expects.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MessageError {
    /// Sent by a build with another message layout.
    #[error("{message}: layout version {found}, this build speaks version {MESSAGE_VERSION}")]
    Version {
        /// Message type.
        message: &'static str,
        /// Version found in the header.
        found: u32,
    },
    /// The payload size does not match this build's type.
    #[error("{message}: {found} bytes, this build's {message} is {expected} bytes")]
    Size {
        /// Message type.
        message: &'static str,
        /// Size in the header.
        found: u32,
        /// `size_of` here.
        expected: u32,
    },
    /// A field holds a code its concept does not have.
    #[error("{message}.{field}: {code}")]
    Code {
        /// Message type.
        message: &'static str,
        /// The field.
        field: &'static str,
        /// What was wrong with it.
        code: marta_vocab::CodeError,
    },
    /// The frame's dimensions do not fit its buffers.
    #[error("{message}: {width}×{height} pixels do not fit a {max}-pixel buffer")]
    Dimensions {
        /// Message type.
        message: &'static str,
        /// Width in the message.
        width: u32,
        /// Height in the message.
        height: u32,
        /// Pixels the buffers hold.
        max: usize,
    },
}

/// Reads an optional code field of a message (its "none" code is `None`), naming the
/// field on error.
pub fn optional<T: marta_vocab::OptionalCode>(
    message: &'static str,
    field: &'static str,
    value: u32,
) -> Result<Option<T>, MessageError> {
    T::from_code(value).map_err(|code| MessageError::Code {
        message,
        field,
        code,
    })
}

/// Reads a code field of a message through `TryFrom`, naming the field on error.
pub fn code<T: TryFrom<u32, Error = marta_vocab::CodeError>>(
    message: &'static str,
    field: &'static str,
    value: u32,
) -> Result<T, MessageError> {
    T::try_from(value).map_err(|code| MessageError::Code {
        message,
        field,
        code,
    })
}

/// The first 24 bytes of every message (six `u32`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Header"))]
pub struct Header {
    /// [`MESSAGE_VERSION`] of the sender.
    pub version: u32,
    /// `size_of` the whole message at the sender.
    pub size: u32,
    /// Episode, 1-based.
    pub episode: u32,
    /// Step within the episode, 0-based.
    pub step: u32,
    /// [`Phase`] code: whether this message begins its episode.
    pub phase: u32,
    /// Reserved, 0.
    pub reserved: u32,
}

// The header's documented size.
const _: () = assert!(std::mem::size_of::<Header>() == 24);

/// Where a message stands in its episode: the first message of an episode says so
/// explicitly, and every actor begins its episode on it.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// A step within a running episode.
    Step = 0,
    /// The first message of a new episode.
    Begin = 1,
}

impl TryFrom<u32> for Phase {
    type Error = marta_vocab::CodeError;
    fn try_from(value: u32) -> Result<Self, Self::Error> {
        match value {
            0 => Ok(Phase::Step),
            1 => Ok(Phase::Begin),
            _ => Err(marta_vocab::CodeError {
                concept: "Phase",
                value,
            }),
        }
    }
}

impl Header {
    /// Whether this message begins its episode.
    pub fn begins_episode(&self) -> bool {
        self.phase == Phase::Begin as u32
    }
}

/// A message type with a header.
pub trait Message: Pod {
    /// The type's name, also its service type name.
    const NAME: &'static str;
    /// Its topic in the actor graph.
    const TOPIC: Topic;
    /// The header.
    fn header(&self) -> &Header;
    /// The header, mutable.
    fn header_mut(&mut self) -> &mut Header;

    /// Stamps the header with this build's version and size, as a step message.
    fn stamp(&mut self, episode: u32, step: u32) {
        self.stamp_phase(episode, step, Phase::Step);
    }

    /// Stamps the header with this build's version, size and `phase`.
    fn stamp_phase(&mut self, episode: u32, step: u32, phase: Phase) {
        *self.header_mut() = Header {
            version: MESSAGE_VERSION,
            size: std::mem::size_of::<Self>() as u32,
            episode,
            step,
            phase: phase as u32,
            reserved: 0,
        };
    }

    /// Checks a received message's version and size.
    fn check(&self) -> Result<(), MessageError> {
        let h = self.header();
        if h.version != MESSAGE_VERSION {
            return Err(MessageError::Version {
                message: Self::NAME,
                found: h.version,
            });
        }
        let expected = std::mem::size_of::<Self>() as u32;
        if h.size != expected {
            return Err(MessageError::Size {
                message: Self::NAME,
                found: h.size,
                expected,
            });
        }
        code::<Phase>(Self::NAME, "header.phase", h.phase)?;
        Ok(())
    }

    /// A zeroed message on the heap (frames are too large for a thread's stack).
    fn boxed() -> Box<Self> {
        bytemuck::zeroed_box()
    }
}

/// A message from its bytes, exactly `size_of::<T>()` of them, checked as a receiver
/// checks it (version, size, phase). Copies into a fresh box, so the bytes need no
/// alignment.
pub fn decode<T: Message>(bytes: &[u8]) -> Result<Box<T>, MessageError> {
    let mut m = T::boxed();
    let dst = bytemuck::bytes_of_mut(&mut *m);
    if bytes.len() != dst.len() {
        return Err(MessageError::Size {
            message: T::NAME,
            found: u32::try_from(bytes.len()).unwrap_or(u32::MAX),
            expected: dst.len() as u32,
        });
    }
    dst.copy_from_slice(bytes);
    m.check()?;
    Ok(m)
}

macro_rules! message {
    ($t:ident, $name:literal, $topic:ident) => {
        impl $crate::messages::Message for $t {
            const NAME: &'static str = $name;
            const TOPIC: $crate::graph::Topic = $crate::graph::Topic::$topic;
            fn header(&self) -> &$crate::messages::Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::messages::Header {
                &mut self.header
            }
        }
    };
}

/// `goals` and `set_goals` for a message with the goal fields (`goal_color`,
/// `goal_distance`, `goal_region`): the control attention works with, and the step
/// log that records volition's goals.
macro_rules! goal_accessors {
    ($t:ty) => {
        impl $t {
            /// The goals it carries; a bad region code is an error.
            pub fn goals(&self) -> Result<marta_vocab::Goals, $crate::messages::MessageError> {
                use $crate::messages::code;
                Ok(marta_vocab::Goals {
                    color: self.goal_color,
                    distance: self.goal_distance,
                    region: code(Self::NAME, "goal_region", self.goal_region)?,
                })
            }

            /// Writes `goals` into it.
            pub fn set_goals(&mut self, goals: &marta_vocab::Goals) {
                (self.goal_color, self.goal_distance) = (goals.color, goals.distance);
                self.goal_region = u32::from(goals.region);
            }
        }
    };
}

mod control;
mod lifecycle;
mod log;
mod salience;
mod sensed;

pub use control::{AttentionControl, Command, CommandKind};
pub use lifecycle::{Hello, Settled};
pub use log::{StepLog, sighting_flags};
pub use salience::{Salience, salience_flags};
pub use sensed::{Body, Frame, body_flags};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stamped_message_passes_its_check() {
        let mut c = Command::zeroed();
        c.stamp(3, 7);
        assert_eq!(c.check(), Ok(()));
        assert_eq!((c.header.episode, c.header.step), (3, 7));
    }

    #[test]
    fn a_wrong_version_is_rejected_with_a_clear_error() {
        let mut f = Frame::boxed();
        f.stamp(1, 0);
        f.header.version = 99;
        let e = f.check().unwrap_err();
        assert_eq!(
            e,
            MessageError::Version {
                message: "marta::Frame",
                found: 99
            }
        );
        assert!(e.to_string().contains("version 99"));
    }

    #[test]
    fn a_wrong_size_is_rejected_with_a_clear_error() {
        let mut s = Salience::boxed();
        s.stamp(1, 0);
        s.header.size -= 4;
        assert!(matches!(
            s.check(),
            Err(MessageError::Size {
                message: "marta::Salience",
                ..
            })
        ));
    }

    #[test]
    fn frames_hold_the_largest_stage() {
        let f = Frame::boxed();
        assert_eq!(f.rgb.len(), 3 * 256 * 256);
        assert_eq!(f.depth.len(), 256 * 256);
        assert!(std::mem::size_of::<Frame>() < 600 * 1024);
    }
}
