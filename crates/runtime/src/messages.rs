//! The messages codelets exchange: fixed-layout (`#[repr(C)]`, no padding, no
//! pointers) so they can live in shared memory, sized for the largest stage (256²).
//! Every message starts with a [`Header`] whose version and size are checked on
//! receipt.

use bytemuck::{Pod, Zeroable};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

/// The message layout version; bump it whenever a message changes.
pub const MESSAGE_VERSION: u32 = 1;
/// The largest image side.
pub const MAX_SIDE: usize = 256;
/// The largest number of pixels.
pub const MAX_PIXELS: usize = MAX_SIDE * MAX_SIDE;
/// Cells of every attention map.
pub const CELLS: usize = 256;
/// The most actions of any stage.
pub const MAX_ACTIONS: usize = 17;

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
}

/// The first 16 bytes of every message.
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
}

/// A message type with a header.
pub trait Message: Pod {
    /// The type's name, also its service type name.
    const NAME: &'static str;
    /// The header.
    fn header(&self) -> &Header;
    /// The header, mutable.
    fn header_mut(&mut self) -> &mut Header;

    /// Stamps the header with this build's version and size.
    fn stamp(&mut self, episode: u32, step: u32) {
        *self.header_mut() = Header {
            version: MESSAGE_VERSION,
            size: std::mem::size_of::<Self>() as u32,
            episode,
            step,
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
        Ok(())
    }

    /// A zeroed message on the heap (frames are too large for a thread's stack).
    fn boxed() -> Box<Self> {
        bytemuck::zeroed_box()
    }
}

macro_rules! message {
    ($t:ty, $name:literal) => {
        impl Message for $t {
            const NAME: &'static str = $name;
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    };
}

/// Frame flags.
pub mod frame_flags {
    /// Marta fell.
    pub const FELL: u32 = 1;
    /// The last command asked for a joint beyond its limit.
    pub const LIMIT_EXCEEDED: u32 = 2;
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
    /// [`frame_flags`].
    pub flags: u32,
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
message!(Frame, "marta::Frame");

impl Frame {
    /// Pixels in use.
    pub fn pixels(&self) -> usize {
        (self.width * self.height) as usize
    }
}

/// Salience flags.
pub mod salience_flags {
    /// There is a winner (its fields are valid).
    pub const WINNER: u32 = 1;
    /// The winner is top-down.
    pub const WINNER_TOP_DOWN: u32 = 2;
    /// The winner's block changed since the last frame: a moving stimulus.
    pub const WINNER_MOVING: u32 = 4;
    /// Copied from the frame: Marta fell.
    pub const FELL: u32 = 8;
    /// Copied from the frame: a joint limit was exceeded.
    pub const LIMIT_EXCEEDED: u32 = 16;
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
    /// The emphasis in force (see [`AttentionControl::emphasis`]).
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
message!(Salience, "marta::Salience");

/// What a command asks of `sim`.
pub mod command_kind {
    /// Apply the action and step the world.
    pub const STEP: u32 = 0;
    /// Reset the world for a new episode with `seed`.
    pub const RESET: u32 = 1;
    /// Stop.
    pub const SHUTDOWN: u32 = 2;
}

/// cognition (or the launcher) → `sim`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Command"))]
pub struct Command {
    /// Header.
    pub header: Header,
    /// [`command_kind`].
    pub kind: u32,
    /// Action id, 1–17 (0 for none).
    pub action: u32,
    /// Change of the yaw target, radians.
    pub yaw_delta: f32,
    /// Change of the pitch target, radians.
    pub pitch_delta: f32,
    /// The episode's seed, for `RESET`.
    pub seed: u64,
}
message!(Command, "marta::Command");

/// cognition → attention: fovea, emphasis and goals.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::AttentionControl"))]
pub struct AttentionControl {
    /// Header.
    pub header: Header,
    /// 0 none, 1 colour, 2 distance, 3 region.
    pub emphasis: u32,
    /// Goal region 0–4 (4 = centre).
    pub goal_region: u32,
    /// Goal colour, 0–255.
    pub goal_color: [f32; 3],
    /// Goal distance, metres.
    pub goal_distance: f32,
    /// Fovea region 0–4.
    pub fovea: u32,
    /// Reserved, 0.
    pub reserved: u32,
}
message!(AttentionControl, "marta::AttentionControl");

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
    /// 0 explore, 1 exploit, 2 curious, 3 none.
    pub choice: u32,
    /// 1 when the state had no row yet.
    pub new_row: u32,
    /// Reward terms: new row, actuator, top-down, penalty.
    pub reward: [f32; 4],
    /// ε this episode.
    pub epsilon: f32,
    /// Curiosity activation.
    pub curiosity: f32,
    /// 0 running, 1 fell, 2 joint limit, 3 no salience, 4 max steps.
    pub end: u32,
    /// Actions in this stage.
    pub actions: u32,
    /// The recalled Q-row.
    pub q_values: [f32; MAX_ACTIONS],
}
message!(StepLog, "marta::StepLog");

/// Actor → launcher: "my ports are up" (sent once, after every port is created).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::Hello"))]
pub struct Hello {
    /// Header.
    pub header: Header,
    /// 0 sim, 1 attention, 2 cognition, 3 recorder.
    pub actor: u32,
    /// The actor's process id.
    pub pid: u32,
}
message!(Hello, "marta::Hello");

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
