//! marta's shared vocabulary: the concepts that sim, attention and cognition all
//! speak of, defined once. Each becomes a `u32` code at the message boundary through
//! `TryFrom<u32>`; a bad code is a [`CodeError`] naming the concept and the value,
//! never a silent default.

mod action;
mod goals;
mod region;
mod term;

pub use action::{ActionGroup, ActionId};
pub use goals::Goals;
pub use region::Region;
pub use term::{Judge, Part, RewardTerms, Term};

/// The grid every attention map and the salience state live on: 16 × 16 cells,
/// row-major, row 0 at the top of the image.
pub mod grid {
    /// Cells per side.
    pub const SIDE: usize = 16;
    /// Cells per map.
    pub const CELLS: usize = SIDE * SIDE;
}

/// The most actions any stage has (stage 4's 19), the width of a memory row.
pub const MAX_ACTIONS: usize = ActionId::MAX as usize;

use serde::{Deserialize, Serialize};

/// A code that names no value of its concept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{concept}: no such code {value}")]
pub struct CodeError {
    /// Which concept (`Stage`, `Region`, …).
    pub concept: &'static str,
    /// The code received.
    pub value: u32,
}

/// Defines `TryFrom<u32>` and `From<T> for u32` for a fieldless `#[repr(u32)]` enum.
macro_rules! codes {
    ($t:ident { $($v:ident),+ $(,)? }) => {
        impl TryFrom<u32> for $t {
            type Error = CodeError;
            fn try_from(value: u32) -> Result<Self, CodeError> {
                $(if value == $t::$v as u32 { return Ok($t::$v); })+
                Err(CodeError { concept: stringify!($t), value })
            }
        }
        impl From<$t> for u32 {
            fn from(v: $t) -> u32 {
                v as u32
            }
        }
    };
}
pub(crate) use codes;

/// A concept whose message field also has a code for "none" (no emphasis, the episode
/// still running, no choice, no limit).
pub trait OptionalCode: TryFrom<u32, Error = CodeError> + Into<u32> + Copy {
    /// The code of none.
    const NONE: u32;

    /// The message code of an optional value.
    fn code(v: Option<Self>) -> u32 {
        v.map_or(Self::NONE, Into::into)
    }

    /// The optional value of a message code.
    fn from_code(code: u32) -> Result<Option<Self>, CodeError> {
        (code != Self::NONE)
            .then(|| Self::try_from(code))
            .transpose()
    }
}

impl OptionalCode for Emphasis {
    const NONE: u32 = 0;
}

impl OptionalCode for EpisodeEnd {
    const NONE: u32 = 0;
}

impl OptionalCode for JointLimit {
    const NONE: u32 = 0;
}

impl OptionalCode for Choice {
    const NONE: u32 = 3;
}

/// A sensorimotor substage of the curriculum: Piaget's first three (the paper's), and
/// the fourth (ours: the object behind a screen, a trace of where it went).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum Stage {
    /// Use of reflexes: motor and virtual actions, 10 of them.
    One = 1,
    /// Primary circular reactions: the same actions on a moving stimulus.
    Two = 2,
    /// Secondary circular reactions: attention-guided and top-down actions, 17 in all.
    Three = 3,
    /// Coordination of secondary schemata (ours, not the paper's): stage 3's actions
    /// and the trace's two, 19 in all; the Pioneer passes behind screens.
    Four = 4,
}
codes!(Stage {
    One,
    Two,
    Three,
    Four
});

impl Stage {
    /// The stages in curriculum order.
    pub const ALL: [Stage; 4] = [Stage::One, Stage::Two, Stage::Three, Stage::Four];
    /// The last stage of [`Stage::ALL`].
    pub const LAST: Stage = Stage::ALL[Stage::ALL.len() - 1];
    /// The stages before the last: those whose memory a later stage can start from.
    pub const EARLIER: &[Stage] = match Stage::ALL.split_last() {
        Some((_, earlier)) => earlier,
        None => &[],
    };

    /// The stage number, 1–4.
    pub fn number(self) -> u8 {
        self as u8
    }

    /// How many actions the stage has: 10 in stages 1–2, 17 in stage 3, 19 in stage 4.
    pub fn actions(self) -> usize {
        match self {
            Stage::One | Stage::Two => 10,
            Stage::Three => 17,
            Stage::Four => ActionId::MAX as usize,
        }
    }

    /// Whether working memory keeps a trace of a lost Pioneer (stage 4, ours).
    pub fn has_trace(self) -> bool {
        self >= Stage::Four
    }

    /// The action ids of the stage, in Q-row order (id k is column k − 1).
    pub fn action_ids(self) -> impl Iterator<Item = ActionId> {
        (0..self.actions()).filter_map(ActionId::from_index)
    }
}

impl TryFrom<u8> for Stage {
    type Error = CodeError;
    fn try_from(v: u8) -> Result<Self, CodeError> {
        Stage::try_from(u32::from(v))
    }
}

impl From<Stage> for u8 {
    fn from(s: Stage) -> u8 {
        s.number()
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.number())
    }
}

/// The top-down feature map an action emphasises (actions 15–17).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Emphasis {
    /// The goal colour.
    Color = 1,
    /// The goal distance.
    Distance = 2,
    /// The goal region.
    Region = 3,
}
codes!(Emphasis {
    Color,
    Distance,
    Region
});

/// Why an episode ended.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EpisodeEnd {
    /// Marta fell (camera below 0.35 m or torso tilt above 45°).
    Fell = 1,
    /// An action would have driven a joint beyond its limit.
    JointLimit = 2,
    /// No salience for too many steps in a row.
    NoSalience = 3,
    /// The step limit was reached; not a failure.
    MaxSteps = 4,
}
codes!(EpisodeEnd {
    Fell,
    JointLimit,
    NoSalience,
    MaxSteps
});

impl EpisodeEnd {
    /// All four, in code order.
    pub const ALL: [EpisodeEnd; 4] = [
        EpisodeEnd::Fell,
        EpisodeEnd::JointLimit,
        EpisodeEnd::NoSalience,
        EpisodeEnd::MaxSteps,
    ];

    /// A failure: penalised, and terminal for learning.
    pub fn is_failure(self) -> bool {
        !matches!(self, EpisodeEnd::MaxSteps)
    }

    /// Its name in logs and in `metrics.csv`.
    pub fn name(self) -> &'static str {
        match self {
            EpisodeEnd::Fell => "fell",
            EpisodeEnd::JointLimit => "joint-limit",
            EpisodeEnd::NoSalience => "no-salience",
            EpisodeEnd::MaxSteps => "max-steps",
        }
    }

    /// The end with this name.
    pub fn from_name(name: &str) -> Option<EpisodeEnd> {
        Self::ALL.into_iter().find(|e| e.name() == name)
    }
}

impl std::fmt::Display for EpisodeEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Which joint limit a requested target lay beyond (the target was clamped to it).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointLimit {
    /// The neck's yaw below its lower limit (turning right).
    YawLow = 1,
    /// The neck's yaw above its upper limit (turning left).
    YawHigh = 2,
    /// The head's pitch below its lower limit (looking up).
    PitchLow = 3,
    /// The head's pitch above its upper limit (looking down).
    PitchHigh = 4,
}
codes!(JointLimit {
    YawLow,
    YawHigh,
    PitchLow,
    PitchHigh
});

impl JointLimit {
    /// All four, in code order.
    pub const ALL: [JointLimit; 4] = [
        JointLimit::YawLow,
        JointLimit::YawHigh,
        JointLimit::PitchLow,
        JointLimit::PitchHigh,
    ];

    /// The limit with this name.
    pub fn from_name(name: &str) -> Option<JointLimit> {
        Self::ALL.into_iter().find(|l| l.name() == name)
    }

    /// Its name in `metrics.csv`.
    pub fn name(self) -> &'static str {
        match self {
            JointLimit::YawLow => "yaw-low",
            JointLimit::YawHigh => "yaw-high",
            JointLimit::PitchLow => "pitch-low",
            JointLimit::PitchHigh => "pitch-high",
        }
    }
}

impl Emphasis {
    /// Its name in `metrics.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Emphasis::Color => "color",
            Emphasis::Distance => "distance",
            Emphasis::Region => "region",
        }
    }
}

impl Region {
    /// Its name in `metrics.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Region::TopLeft => "top-left",
            Region::TopRight => "top-right",
            Region::BottomLeft => "bottom-left",
            Region::BottomRight => "bottom-right",
            Region::Centre => "centre",
        }
    }
}

/// How the decision maker chose an action.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Choice {
    /// A uniformly random action (exploration, probability ε).
    Explore = 0,
    /// The greedy action.
    Exploit = 1,
    /// A random untried action, picked by curiosity while exploiting.
    Curious = 2,
}
codes!(Choice {
    Explore,
    Exploit,
    Curious
});

impl Choice {
    /// Its name in recordings: `explore`, `exploit` or `curious`.
    pub fn name(self) -> &'static str {
        match self {
            Choice::Explore => "explore",
            Choice::Exploit => "exploit",
            Choice::Curious => "curious",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_round_trips() {
        for s in Stage::ALL {
            assert_eq!(Stage::try_from(u32::from(s)), Ok(s));
        }
        for e in [Emphasis::Color, Emphasis::Distance, Emphasis::Region] {
            assert_eq!(Emphasis::from_code(Emphasis::code(Some(e))), Ok(Some(e)));
        }
        assert_eq!(Emphasis::from_code(0), Ok(None));
        for e in EpisodeEnd::ALL {
            assert_eq!(
                EpisodeEnd::from_code(EpisodeEnd::code(Some(e))),
                Ok(Some(e))
            );
            assert_eq!(EpisodeEnd::from_name(e.name()), Some(e));
        }
        for c in [Choice::Explore, Choice::Exploit, Choice::Curious] {
            assert_eq!(Choice::from_code(Choice::code(Some(c))), Ok(Some(c)));
        }
        assert_eq!(Choice::from_code(3), Ok(None));
        for l in [
            JointLimit::YawLow,
            JointLimit::YawHigh,
            JointLimit::PitchLow,
            JointLimit::PitchHigh,
        ] {
            assert_eq!(
                JointLimit::from_code(JointLimit::code(Some(l))),
                Ok(Some(l))
            );
        }
        assert!(JointLimit::from_code(5).is_err());
    }

    #[test]
    fn a_bad_code_is_an_error_naming_the_concept_and_value() {
        let e = Emphasis::from_code(9).unwrap_err();
        assert_eq!(e.to_string(), "Emphasis: no such code 9");
        assert!(Stage::try_from(0u32).is_err());
        assert!(Stage::try_from(5u8).is_err());
        assert_eq!(
            Region::try_from(5u32).unwrap_err().to_string(),
            "Region: no such code 5"
        );
        assert!(EpisodeEnd::from_code(5).is_err());
        assert!(Choice::from_code(4).is_err());
    }

    #[test]
    fn stages_read_from_toml_as_numbers() {
        #[derive(Deserialize)]
        struct S {
            stage: Stage,
        }
        let s: S = toml::from_str("stage = 2").unwrap();
        assert_eq!(s.stage, Stage::Two);
        assert!(toml::from_str::<S>("stage = 5").is_err());
        assert_eq!(Stage::Four.actions(), 19);
        assert_eq!(Stage::Three.actions(), 17);
        assert_eq!(Stage::One.action_ids().count(), 10);
    }
}
