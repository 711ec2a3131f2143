//! The messages codelets exchange: fixed-layout (`#[repr(C)]`, no padding, no
//! pointers) so they can live in shared memory, sized for the largest stage (256²).
//! Every message starts with a [`Header`] whose version and size are checked on
//! receipt. Domain codes (stage, emphasis, region, choice, episode end, action) travel
//! as `u32` and are read back through `TryFrom`, so a bad code is an error.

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
        impl Message for $t {
            const NAME: &'static str = $name;
            const TOPIC: Topic = Topic::$topic;
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    };
}

/// Body flags.
pub mod body_flags {
    /// Marta fell.
    pub const FELL: u32 = 1;
}

/// `sim` → attention (and the recorder): what the camera saw and the world's state.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Frame"))]
pub struct Frame {
    /// Header.
    pub header: Header,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// Measured neck yaw, radians.
    pub yaw: f32,
    /// Measured head pitch, radians.
    pub pitch: f32,
    /// Camera pose: x, y, z, then the quaternion x, y, z, w.
    pub camera: [f32; 7],
    /// Pioneer x, y, heading.
    pub pioneer: [f32; 3],
    /// Colour, 3 bytes per pixel, the first `width·height` pixels used.
    pub rgb: [u8; 3 * MAX_PIXELS],
    /// Linear depth, metres.
    pub depth: [f32; MAX_PIXELS],
    /// Object ids.
    pub ids: [u16; MAX_PIXELS],
}
message!(Frame, "marta::Frame", Frame);

impl Frame {
    /// Pixels in use.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Checks the header, then that the dimensions fit the buffers.
    pub fn check_all(&self) -> Result<(), MessageError> {
        self.check()?;
        if self.width == 0 || self.height == 0 || self.pixels() > MAX_PIXELS {
            return Err(MessageError::Dimensions {
                message: Self::NAME,
                width: self.width,
                height: self.height,
                max: MAX_PIXELS,
            });
        }
        Ok(())
    }
}

/// `sim` → cognition: the body's state after the step, straight from the world.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Body"))]
pub struct Body {
    /// Header.
    pub header: Header,
    /// [`body_flags`].
    pub flags: u32,
    /// Measured neck yaw, radians.
    pub yaw: f32,
    /// Measured head pitch, radians.
    pub pitch: f32,
    /// [`JointLimit`](marta_vocab::JointLimit) code of the limit the last command asked
    /// to pass (0 none).
    pub limit: u32,
}
message!(Body, "marta::Body", Body);

/// Salience flags.
pub mod salience_flags {
    /// There is a winner (its fields are valid).
    pub const WINNER: u32 = 1;
    /// The winner is top-down.
    pub const WINNER_TOP_DOWN: u32 = 2;
    /// The winner's block changed since the last frame: a moving stimulus.
    pub const WINNER_MOVING: u32 = 4;
}

/// attention → cognition (and the recorder): the maps and the winner.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Salience"))]
pub struct Salience {
    /// Header.
    pub header: Header,
    /// [`salience_flags`].
    pub flags: u32,
    /// Winning cell, `row * 16 + col`.
    pub winner_cell: u32,
    /// Its salience.
    pub winner_salience: f32,
    /// The active top-down map's value at the winner (0 without emphasis).
    pub top_down_at_winner: f32,
    /// Mean colour of the winner's block, 0–255.
    pub winner_color: [f32; 3],
    /// Mean depth of the winner's block, metres.
    pub winner_depth: f32,
    /// The [`Emphasis`](marta_vocab::Emphasis) code in force (0 none).
    pub emphasis: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// F_R, F_G, F_B, F_D.
    pub bottom_up: [[f32; CELLS]; 4],
    /// The emphasised top-down map (zeros without emphasis).
    pub top_down: [f32; CELLS],
    /// Combined feature map C.
    pub combined: [f32; CELLS],
    /// Attentional map M.
    pub attentional: [f32; CELLS],
    /// Salience map L.
    pub salience: [f32; CELLS],
}
message!(Salience, "marta::Salience", Salience);

impl Salience {
    /// Checks the header, then that a winner's cell lies on the grid.
    pub fn check_all(&self) -> Result<(), MessageError> {
        self.check()?;
        if self.flags & salience_flags::WINNER != 0 && self.winner_cell as usize >= CELLS {
            return Err(MessageError::Code {
                message: Self::NAME,
                field: "winner_cell",
                code: marta_vocab::CodeError {
                    concept: "cell",
                    value: self.winner_cell,
                },
            });
        }
        Ok(())
    }
}

/// What a command asks of `sim`.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandKind {
    /// Apply the action and step the world.
    Step = 0,
    /// Begin a new episode: reset the world with `seed`.
    Begin = 1,
    /// Stop.
    Shutdown = 2,
}

impl TryFrom<u32> for CommandKind {
    type Error = marta_vocab::CodeError;
    fn try_from(value: u32) -> Result<Self, Self::Error> {
        [CommandKind::Step, CommandKind::Begin, CommandKind::Shutdown]
            .into_iter()
            .find(|k| *k as u32 == value)
            .ok_or(marta_vocab::CodeError {
                concept: "CommandKind",
                value,
            })
    }
}

/// cognition (or the launcher) → `sim`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Command"))]
pub struct Command {
    /// Header.
    pub header: Header,
    /// [`CommandKind`] code.
    pub kind: u32,
    /// [`ActionId`](marta_vocab::ActionId), 1–17 (0 for none).
    pub action: u32,
    /// Change of the yaw target, radians.
    pub yaw_delta: f32,
    /// Change of the pitch target, radians.
    pub pitch_delta: f32,
    /// The world's seed, for `Begin`.
    pub seed: u64,
}
message!(Command, "marta::Command", Command);

impl Command {
    /// The command that begins `episode` with the world seed `seed`.
    pub fn begin(episode: u32, seed: u64) -> Self {
        let mut c = Self::zeroed();
        c.kind = CommandKind::Begin as u32;
        c.seed = seed;
        c.stamp_phase(episode, 0, Phase::Begin);
        c
    }

    /// The command that stops the actors.
    pub fn shutdown() -> Self {
        let mut c = Self::zeroed();
        c.kind = CommandKind::Shutdown as u32;
        c.stamp(0, 0);
        c
    }

    /// Its kind, checked.
    pub fn kind(&self) -> Result<CommandKind, MessageError> {
        code(Self::NAME, "kind", self.kind)
    }
}

/// `goals` and `set_goals` for a message with the goal fields (`goal_color`,
/// `goal_distance`, `goal_region`): the control attention works with, and the step
/// log that records volition's goals.
macro_rules! goal_accessors {
    ($t:ty) => {
        impl $t {
            /// The goals it carries; a bad region code is an error.
            pub fn goals(&self) -> Result<marta_vocab::Goals, MessageError> {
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

/// cognition → attention: the emphasis and the goals.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::AttentionControl"))]
pub struct AttentionControl {
    /// Header.
    pub header: Header,
    /// [`Emphasis`](marta_vocab::Emphasis) code, 0 for none.
    pub emphasis: u32,
    /// [`Region`](marta_vocab::Region) code of the goal region.
    pub goal_region: u32,
    /// Goal colour, 0–255.
    pub goal_color: [f32; 3],
    /// Goal distance, metres.
    pub goal_distance: f32,
}
message!(AttentionControl, "marta::AttentionControl", Control);

impl AttentionControl {
    /// What attention works with before cognition's first command of an episode: no
    /// emphasis, the centre and `goal_distance` as goals (the goal colour is unused
    /// without emphasis).
    pub fn initial(episode: u32, goal_distance: f32) -> Self {
        let mut c = Self::zeroed();
        c.goal_region = marta_vocab::Region::Centre as u32;
        c.goal_distance = goal_distance;
        c.stamp_phase(episode, 0, Phase::Begin);
        c
    }
}
goal_accessors!(AttentionControl);

/// cognition → the recorder and the launcher: one step's learning record.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::StepLog"))]
pub struct StepLog {
    /// Header.
    pub header: Header,
    /// The state (u16 in a u32).
    pub state: u32,
    /// The chosen action id (0 when the episode ended).
    pub action: u32,
    /// [`Choice`](marta_vocab::Choice) code (3 for none).
    pub choice: u32,
    /// 1 when the state had no row yet.
    pub new_row: u32,
    /// Reward terms: new row, actuator, top-down, curiosity, penalty, bonus.
    pub reward: [f32; 6],
    /// ε this episode.
    pub epsilon: f32,
    /// Curiosity activation.
    pub curiosity: f32,
    /// [`EpisodeEnd`](marta_vocab::EpisodeEnd) code, 0 while running.
    pub end: u32,
    /// Actions in this stage.
    pub actions: u32,
    /// The recalled Q-row.
    pub q_values: [f32; MAX_ACTIONS],
    /// [`JointLimit`](marta_vocab::JointLimit) code the body reported this step (0 none).
    pub limit: u32,
    /// [`Emphasis`](marta_vocab::Emphasis) code in force after this step's action.
    pub emphasis: u32,
    /// [`Region`](marta_vocab::Region) code of volition's region goal.
    pub goal_region: u32,
    /// Volition's distance goal, metres.
    pub goal_distance: f32,
    /// Volition's colour goal, 0–255.
    pub goal_color: [f32; 3],
}
message!(StepLog, "marta::StepLog", StepLog);

goal_accessors!(StepLog);

impl StepLog {
    /// How the episode ended with this step, checked.
    pub fn end(&self) -> Result<Option<marta_vocab::EpisodeEnd>, MessageError> {
        optional(Self::NAME, "end", self.end)
    }

    /// The reward terms, by name.
    pub fn terms(&self) -> marta_vocab::RewardTerms {
        marta_vocab::RewardTerms::from_array(self.reward)
    }

    /// The step's reward: its terms summed in their order.
    pub fn reward_total(&self) -> f32 {
        self.reward.iter().sum()
    }
}

/// Actor → launcher: "my ports are up" (sent once, after every port is created).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Hello"))]
pub struct Hello {
    /// Header.
    pub header: Header,
    /// The [`Actor`](crate::graph::Actor) code.
    pub actor: u32,
    /// The actor's process id.
    pub pid: u32,
}
message!(Hello, "marta::Hello", Hello);

/// Recorder → launcher: stamped with episode k, "what I kept of episode k is final"
/// (its file written and renamed); the launcher counts the episode done only then.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Settled"))]
pub struct Settled {
    /// Header, stamped with the episode.
    pub header: Header,
    /// The [`Actor`](crate::graph::Actor) code of the actor that settled.
    pub actor: u32,
    /// Reserved, 0.
    pub reserved: u32,
}
message!(Settled, "marta::Settled", Settled);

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
