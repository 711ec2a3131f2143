//! The 17 actions of the paper's figure, their groups and the per-stage sets.

/// An action id, 1 to 17.
pub type ActionId = u8;

/// What kind of actuator an action drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionGroup {
    /// Neck and head motors (1–5).
    Motor,
    /// The virtual "eye": the fovea region (6–10).
    Virtual,
    /// Motor steps guided by attention (11–14, stage 3).
    Attentional,
    /// Top-down emphasis (15–17, stage 3).
    TopDown,
}

/// The group of an action id.
pub fn group(id: ActionId) -> Option<ActionGroup> {
    match id {
        1..=5 => Some(ActionGroup::Motor),
        6..=10 => Some(ActionGroup::Virtual),
        11..=14 => Some(ActionGroup::Attentional),
        15..=17 => Some(ActionGroup::TopDown),
        _ => None,
    }
}

/// Whether the reward's motor rule applies (ids 1–5 and 11–14).
pub fn is_motor(id: ActionId) -> bool {
    matches!(
        group(id),
        Some(ActionGroup::Motor | ActionGroup::Attentional)
    )
}

/// A short name for logs.
pub fn name(id: ActionId) -> &'static str {
    match id {
        1 => "stay",
        2 => "yaw-",
        3 => "yaw+",
        4 => "pitch-",
        5 => "pitch+",
        6 => "fovea-q0",
        7 => "fovea-q1",
        8 => "fovea-q2",
        9 => "fovea-q3",
        10 => "fovea-centre",
        11 => "yaw-to-winner",
        12 => "pitch-to-winner",
        13 => "yaw-to-fovea",
        14 => "pitch-to-fovea",
        15 => "emphasise-colour",
        16 => "emphasise-distance",
        17 => "emphasise-region",
        _ => "unknown",
    }
}

/// How many actions a stage has: 10 in stages 1–2, 17 in stage 3.
pub fn count(stage: u8) -> usize {
    if stage >= 3 { 17 } else { 10 }
}

/// The action ids of a stage, in Q-row order (id k is column k − 1).
pub fn ids(stage: u8) -> impl Iterator<Item = ActionId> {
    1..=count(stage) as ActionId
}
