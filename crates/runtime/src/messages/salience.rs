//! What attention found: the maps and the winner.

use super::{CELLS, Header, Message, MessageError};
use bytemuck::{Pod, Zeroable};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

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
