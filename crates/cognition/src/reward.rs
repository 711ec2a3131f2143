//! The reward function and the episode's end, each term reported on its own.

use crate::config::MotorReward;
use marta_vocab::{ActionGroup, ActionId, Emphasis, Goals, Region};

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
        // The 4×4 grid's outermost column or row is 4 cells of the 16×16 grid.
        MotorReward::Edge => emerged_within(4, after, yaw, pitch),
        MotorReward::Emerge => emerged_within(8, after, yaw, pitch),
        MotorReward::Toward => toward(before, after, yaw, pitch),
    }
}

/// `edge` (`band` 4) and `emerge` (`band` 8): after a move, the winner lies within
/// `band` cells of the image's side the head moved toward (a step left: the left
/// columns; up: the top rows); after no move, it lies in the centre.
fn emerged_within(band: usize, after: Option<usize>, yaw: f32, pitch: f32) -> bool {
    let Some(w) = after else { return false };
    if yaw == 0.0 && pitch == 0.0 {
        return Region::Centre.contains_cell(w);
    }
    let (row, col) = (w / 16, w % 16);
    let far = 16 - band;
    let yaw_ok = yaw == 0.0 || if yaw > 0.0 { col < band } else { col >= far };
    let pitch_ok = pitch == 0.0 || if pitch > 0.0 { row >= far } else { row < band };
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

/// The actuator term for `action`: the motor rule for the actions that move the head
/// (motor, attentional, 18), the fovea rule (its region holds the winner after the
/// action) for those that move the fovea (virtual, 19).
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
        ActionGroup::Trace if action.is_motor() => motor_on_winner(rule, before, after, yaw, pitch),
        ActionGroup::Virtual | ActionGroup::Trace => after.is_some_and(|w| fovea.contains_cell(w)),
        ActionGroup::TopDown => false,
    }
}

/// The tolerances of the `feature` top-down rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureTolerance {
    /// Largest chromaticity distance (L∞) from the goal colour.
    pub color: f32,
    /// Largest distance from the goal distance, metres.
    pub distance: f32,
    /// Least chromatic saturation of an object (L∞ distance from grey).
    pub saturation: f32,
}

/// The chromaticity of an RGB colour, r, g and b over their sum; lighting that scales
/// a colour (the renderer's shading) leaves it unchanged. Black reads as grey.
pub fn chromaticity(rgb: [f32; 3]) -> [f32; 3] {
    let sum = rgb[0] + rgb[1] + rgb[2];
    if sum <= f32::EPSILON {
        return [1.0 / 3.0; 3];
    }
    rgb.map(|c| c / sum)
}

/// The L∞ distance between two chromaticities.
fn chroma_distance(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max)
}

/// Whether a block of mean colour `rgb` has the goal colour.
pub fn has_goal_color(rgb: [f32; 3], goal: [f32; 3], tol: &FeatureTolerance) -> bool {
    chroma_distance(chromaticity(rgb), chromaticity(goal)) <= tol.color
}

/// Whether a block of mean colour `rgb` and mean depth `depth` is an object (not
/// floor, wall or sky: those are nearly grey) at the goal distance.
pub fn is_object_at(rgb: [f32; 3], depth: f32, goal: f32, tol: &FeatureTolerance) -> bool {
    let saturation = chroma_distance(chromaticity(rgb), [1.0 / 3.0; 3]);
    depth.is_finite() && (depth - goal).abs() <= tol.distance && saturation >= tol.saturation
}

/// The `feature` rule: the winner's cell holds the desired characteristic of
/// `emphasis`. The region emphasis also needs the goal colour or an object at the
/// goal distance, so that emphasis alone (which makes the region salient) never
/// earns it.
pub fn holds_goal(
    emphasis: Emphasis,
    winner: &crate::WinnerInfo,
    goals: &Goals,
    tol: &FeatureTolerance,
) -> bool {
    let color = || has_goal_color(winner.color, goals.color, tol);
    let distance = || is_object_at(winner.color, winner.depth, goals.distance, tol);
    match emphasis {
        Emphasis::Color => color(),
        Emphasis::Distance => distance(),
        Emphasis::Region => goals.region.contains_cell(winner.cell) && (color() || distance()),
    }
}
