//! The 17 actions of the paper's figure and stage 4's two (ours), their groups and
//! the per-stage sets.

use crate::CodeError;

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
    /// Acting on the trace of a lost Pioneer (18–19, stage 4, ours).
    Trace,
}

/// An action id, 1 to 17 as the paper numbers them, 18–19 stage 4's (ours); Q-row
/// column `id − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ActionId(u8);

/// Short names for logs, by id − 1; 11–14 as the default `fovea` reading moves the
/// head (cognition's `AttentionalActions::action_name` names them under any reading).
const NAMES: [&str; ActionId::MAX as usize] = [
    "stay",
    "yaw-",
    "yaw+",
    "pitch-",
    "pitch+",
    "fovea-q0",
    "fovea-q1",
    "fovea-q2",
    "fovea-q3",
    "fovea-centre",
    "yaw-toward-fovea",
    "yaw-away-from-fovea",
    "pitch-toward-fovea",
    "pitch-away-from-fovea",
    "emphasise-colour",
    "emphasise-distance",
    "emphasise-region",
    "yaw-toward-trace",
    "fovea-on-trace",
];

impl ActionId {
    /// The largest id.
    pub const MAX: u8 = 19;
    /// Action 18 (stage 4): the head one step toward the trace's side.
    pub const TOWARD_TRACE: ActionId = ActionId(18);
    /// Action 1: keep the head where it is.
    pub const STAY: ActionId = ActionId(1);

    /// The id `id`, if it is 1–19.
    pub fn new(id: u8) -> Option<Self> {
        (1..=Self::MAX).contains(&id).then_some(Self(id))
    }

    /// The id of Q-row column `index`.
    pub fn from_index(index: usize) -> Option<Self> {
        u8::try_from(index + 1).ok().and_then(Self::new)
    }

    /// The id, 1–19.
    pub fn get(self) -> u8 {
        self.0
    }

    /// Its Q-row column, `id − 1`.
    pub fn index(self) -> usize {
        usize::from(self.0 - 1)
    }

    /// Its group.
    pub fn group(self) -> ActionGroup {
        match self.0 {
            1..=5 => ActionGroup::Motor,
            6..=10 => ActionGroup::Virtual,
            11..=14 => ActionGroup::Attentional,
            15..=17 => ActionGroup::TopDown,
            _ => ActionGroup::Trace,
        }
    }

    /// Whether the reward's motor rule applies: the head moves (ids 1–5, 11–14, 18).
    pub fn is_motor(self) -> bool {
        matches!(self.group(), ActionGroup::Motor | ActionGroup::Attentional)
            || self == Self::TOWARD_TRACE
    }

    /// A short name for logs.
    pub fn name(self) -> &'static str {
        NAMES[self.index()]
    }
}

impl TryFrom<u32> for ActionId {
    type Error = CodeError;
    fn try_from(value: u32) -> Result<Self, CodeError> {
        u8::try_from(value)
            .ok()
            .and_then(Self::new)
            .ok_or(CodeError {
                concept: "ActionId",
                value,
            })
    }
}

impl From<ActionId> for u32 {
    fn from(a: ActionId) -> u32 {
        u32::from(a.0)
    }
}

impl std::fmt::Display for ActionId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_and_groups() {
        assert_eq!(ActionId::new(0), None);
        assert_eq!(ActionId::new(20), None);
        assert_eq!(
            ActionId::new(18).map(ActionId::group),
            Some(ActionGroup::Trace)
        );
        assert!(
            ActionId::TOWARD_TRACE.is_motor() && !ActionId::new(19).is_some_and(ActionId::is_motor)
        );
        assert_eq!(ActionId::from_index(0).map(ActionId::get), Some(1));
        let group = |i| ActionId::new(i).map(ActionId::group);
        assert_eq!(group(5), Some(ActionGroup::Motor));
        assert_eq!(group(6), Some(ActionGroup::Virtual));
        assert_eq!(group(14), Some(ActionGroup::Attentional));
        assert_eq!(group(17), Some(ActionGroup::TopDown));
        assert!(ActionId::try_from(0u32).is_err());
        assert_eq!(
            ActionId::new(17).map(ActionId::name),
            Some("emphasise-region")
        );
    }
}
