//! What the sim sensed: the camera's frame for attention, the body's state for
//! cognition.

use super::{Header, MAX_PIXELS, Message, MessageError};
use bytemuck::{Pod, Zeroable};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

/// Body flags.
pub mod body_flags {
    /// Marta fell.
    pub const FELL: u32 = 1;
    /// A screen stands between the camera and the Pioneer (stage 4's world).
    pub const PIONEER_HIDDEN: u32 = 2;
    /// The Pioneer lies in the gaze cone.
    pub const PIONEER_IN_GAZE: u32 = 4;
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
