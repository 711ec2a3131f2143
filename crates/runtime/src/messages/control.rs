//! What cognition (or the launcher) asks: of the sim a [`Command`], of attention an
//! [`AttentionControl`].

use super::{Header, Message, MessageError, Phase, code};
use bytemuck::{Pod, Zeroable};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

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
