//! The actors' lifecycle: each says when its ports are up, and the recorder when
//! an episode is final.

use super::Header;
use bytemuck::{Pod, Zeroable};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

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
