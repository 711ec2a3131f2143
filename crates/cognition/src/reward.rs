//! The reward function and the episode's end, each term reported on its own.

use crate::config::MotorReward;
use marta_vocab::Region;
use marta_vocab::{ActionGroup, ActionId};

pub use marta_vocab::RewardTerms;

/// The motor rule under `rule`. `yaw` > 0 turns left (toward columns 0–7); `pitch` > 0
/// looks down (toward rows 8–15).
pub fn motor_on_winner(
    rule: MotorReward,
    before: Option<usize>,
    after: Option<usize>,
    yaw: f32,
    pitch: f32,
) -> bool {
    match rule {
        MotorReward::Emerge => emerged(after, yaw, pitch),
        MotorReward::Toward => toward(before, after, yaw, pitch),
    }
}

/// `emerge`: after a move, the winner lies in the half of the image the head moved
/// toward; after no move, it lies in the centre.
fn emerged(after: Option<usize>, yaw: f32, pitch: f32) -> bool {
    let Some(w) = after else { return false };
    if yaw == 0.0 && pitch == 0.0 {
        return Region::Centre.contains_cell(w);
    }
    let (row, col) = (w / 16, w % 16);
    let yaw_ok = yaw == 0.0 || (yaw > 0.0) == (col < 8);
    let pitch_ok = pitch == 0.0 || (pitch > 0.0) == (row >= 8);
    yaw_ok && pitch_ok
}

/// `toward`: the winner is in the centre after the action, or the head moved toward
/// the half where the winner was before it.
fn toward(before: Option<usize>, after: Option<usize>, yaw: f32, pitch: f32) -> bool {
    if after.is_some_and(|w| Region::Centre.contains_cell(w)) {
        return true;
    }
    let Some(w) = before else { return false };
    let (row, col) = (w / 16, w % 16);
    let yaw_toward = (yaw > 0.0 && col < 8) || (yaw < 0.0 && col >= 8);
    let pitch_toward = (pitch > 0.0 && row >= 8) || (pitch < 0.0 && row < 8);
    yaw_toward || pitch_toward
}

/// The actuator term for `action`: the motor rule for motor and attentional actions,
/// the fovea rule (its region holds the winner after the action) for virtual ones.
pub fn actuator_on_winner(
    rule: MotorReward,
    action: ActionId,
    before: Option<usize>,
    after: Option<usize>,
    (yaw, pitch): (f32, f32),
    fovea: Region,
) -> bool {
    match action.group() {
        ActionGroup::Motor | ActionGroup::Attentional => {
            motor_on_winner(rule, before, after, yaw, pitch)
        }
        ActionGroup::Virtual => after.is_some_and(|w| fovea.contains_cell(w)),
        ActionGroup::TopDown => false,
    }
}
