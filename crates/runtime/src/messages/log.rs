//! What cognition learned at each step: its [`StepLog`].

use super::{Header, MAX_ACTIONS, Message, MessageError, optional};
use bytemuck::{Pod, Zeroable};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

/// cognition → the recorder and the launcher: one step's learning record.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend))]
#[cfg_attr(feature = "ipc", type_name("marta::StepLog"))]
pub struct StepLog {
    /// Header.
    pub header: Header,
    /// The state: the view's 16 bits, and the trace's above them (stage 4).
    pub state: u32,
    /// The chosen action id (0 when the episode ended).
    pub action: u32,
    /// [`Choice`](marta_vocab::Choice) code (3 for none).
    pub choice: u32,
    /// 1 when the state had no row yet.
    pub new_row: u32,
    /// Reward terms, in [`Term::ALL`](marta_vocab::Term::ALL)'s order.
    pub reward: [f32; marta_vocab::Term::COUNT],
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
    /// [`sighting_flags`]: what the world saw of the Pioneer (stage 4's screens).
    pub sighting: u32,
}

/// Sighting flags of a step log.
pub mod sighting_flags {
    /// The Pioneer came out from behind a screen at this step.
    pub const REAPPEARED: u32 = 1;
    /// A screen stands between the camera and the Pioneer.
    pub const HIDDEN: u32 = 2;
    /// The Pioneer lies in the gaze cone.
    pub const IN_GAZE: u32 = 4;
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

    /// Whether the Pioneer came out from behind a screen at this step.
    pub fn reappeared(&self) -> bool {
        self.sighting & sighting_flags::REAPPEARED != 0
    }

    /// Whether a screen hid the Pioneer at this step.
    pub fn hidden(&self) -> bool {
        self.sighting & sighting_flags::HIDDEN != 0
    }

    /// The step's reward: its terms summed in their order.
    pub fn reward_total(&self) -> f32 {
        self.terms().total()
    }
}
