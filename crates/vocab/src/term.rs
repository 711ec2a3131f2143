//! The reward's named terms, declared once in the `terms!` table below: each term's
//! name, who judges it, and its columns in an episode's sums. The step log, the
//! episode's sums, `metrics.csv`, the recordings, replay, the results page and the
//! Python dicts all follow the table, in its order.

use crate::{ActionGroup, ActionId};
use std::ops::{Index, IndexMut};

/// Who judges a term.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Judge {
    /// The world (cognition's task), from the action's outcome.
    World,
    /// The learner, from its memory.
    Learner,
}

/// How an episode's sums hold a term: `(column, label)` pairs, the column being
/// `metrics.csv`'s and the recording's field, the label the results page's.
#[derive(Debug, Clone, Copy)]
enum Sums {
    /// In one column.
    Whole(&'static str, &'static str),
    /// Split by the action credited: the virtual actions' (6–10) and every other's.
    ByAction {
        motor: (&'static str, &'static str),
        virtual_actions: (&'static str, &'static str),
    },
}

/// One term's row of the table.
#[derive(Debug, Clone, Copy)]
struct Row {
    name: &'static str,
    doc: &'static str,
    judge: Judge,
    sums: Sums,
    /// The first stage that can pay it; earlier stages' files have no column for it.
    since: u8,
}

/// Declares `Term` (a variant and its one-line doc per term) and its rows, in order.
macro_rules! terms {
    ($(#[doc = $doc:literal] $v:ident: $name:literal, $judge:ident, $sums:expr, since $since:literal;)+) => {
        /// A term of the reward. Every shape holds the terms in this order, and the
        /// reward adds them in it (f32 addition is not associative).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Term {
            $(#[doc = $doc] $v,)+
        }

        impl Term {
            /// How many terms there are.
            pub const COUNT: usize = [$(stringify!($v)),+].len();
            /// Every term, in order.
            pub const ALL: [Term; Term::COUNT] = [$(Term::$v),+];
            const ROWS: [Row; Term::COUNT] = [$(Row {
                name: $name,
                doc: $doc.trim_ascii(),
                judge: Judge::$judge,
                sums: $sums,
                since: $since,
            }),+];
        }
    };
}

// A new term is an entry at the end here and the code that pays it (cognition's task
// for the world's, its agent for the learner's); its columns go at the end of
// `metrics.csv`. Outside Rust, `MARTA_BLESS=1 cargo test -p marta-vocab --test generated`
// writes its fields into the recording's schema and its key into the Python stubs;
// `docs/python.md` describes it (a test checks that it names it).
terms! {
    /// +1: this step created a new procedural-memory row.
    NewRow: "new_row", Learner, Sums::Whole("r_new_row", "new row"), since 1;
    /// +1: the actuator was held on or directed to the attention winner.
    Actuator: "actuator", World, Sums::ByAction {
        motor: ("r_motor", "motor"),
        virtual_actions: ("r_virtual", "virtual"),
    }, since 1;
    /// +1 (stage 3): the winner's cell holds the emphasised goal (by the reading).
    TopDown: "top_down", World, Sums::Whole("r_top_down", "top-down"), since 1;
    /// +c (`curiosity_mode = reward`): the action was untried when chosen.
    Curiosity: "curiosity", Learner, Sums::Whole("r_curiosity", "curiosity"), since 1;
    /// −10: a fall, a joint limit, too long without salience (or, if set, the step limit).
    Penalty: "penalty", World, Sums::Whole("r_penalty", "penalty"), since 1;
    /// The authors' fixed rewards, 0 by default: every step, each attentional action.
    Bonus: "bonus", World, Sums::Whole("r_bonus", "bonus"), since 1;
    /// +1 (stage 4, ours): the Pioneer, out from behind a screen, is in the gaze cone within the window.
    Reacquire: "reacquire", World, Sums::Whole("r_reacquire", "reacquired"), since 4;
}

impl Term {
    /// Its position in [`Term::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Its name: the Python dicts' key and the step recording's field.
    pub const fn name(self) -> &'static str {
        Self::ROWS[self.index()].name
    }

    /// What it pays for, in one line.
    pub const fn doc(self) -> &'static str {
        Self::ROWS[self.index()].doc
    }

    /// Who judges it.
    pub const fn judge(self) -> Judge {
        Self::ROWS[self.index()].judge
    }

    /// Whether `stage` can pay it (its files have its columns).
    pub fn paid_in(self, stage: crate::Stage) -> bool {
        stage.number() >= Self::ROWS[self.index()].since
    }

    /// The term named `name`.
    pub fn from_name(name: &str) -> Option<Term> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }
}

impl Judge {
    /// The terms it judges, in order.
    pub fn terms(self) -> impl Iterator<Item = Term> {
        Term::ALL.into_iter().filter(move |t| t.judge() == self)
    }
}

/// The reward of one step, term by term (the step log carries them in this order).
#[derive(Clone, Copy, PartialEq, Default)]
pub struct RewardTerms([f32; Term::COUNT]);

/// Each term under its name, as a struct of named fields printed (pinned reports hash
/// this text).
impl std::fmt::Debug for RewardTerms {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut s = f.debug_struct("RewardTerms");
        for t in Term::ALL {
            s.field(t.name(), &self[t]);
        }
        s.finish()
    }
}

impl Index<Term> for RewardTerms {
    type Output = f32;
    fn index(&self, t: Term) -> &f32 {
        &self.0[t.index()]
    }
}

impl IndexMut<Term> for RewardTerms {
    fn index_mut(&mut self, t: Term) -> &mut f32 {
        &mut self.0[t.index()]
    }
}

impl RewardTerms {
    /// The terms in [`Term::ALL`]'s order.
    pub fn to_array(&self) -> [f32; Term::COUNT] {
        self.0
    }

    /// The terms from [`Term::ALL`]'s order.
    pub fn from_array(terms: [f32; Term::COUNT]) -> Self {
        Self(terms)
    }

    /// The step's reward: every term, added in order.
    pub fn total(&self) -> f32 {
        self.sum(Term::ALL.into_iter())
    }

    /// The world's reward: the terms it judges, added in order (the learner adds its
    /// own).
    pub fn world(&self) -> f32 {
        self.sum(Judge::World.terms())
    }

    /// `terms` added left to right from the first (no leading zero, so the bits are
    /// those of `a + b + …`).
    fn sum(&self, terms: impl Iterator<Item = Term>) -> f32 {
        terms.map(|t| self[t]).reduce(|a, b| a + b).unwrap_or(0.0)
    }
}

/// A column of an episode's reward sums: a term, or the share of a split one that
/// credited one kind of action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Part(usize);

/// A part's term, its `(column, label)` pair and whether it holds the virtual actions'.
type PartRow = (Term, (&'static str, &'static str), bool);

/// The parts in order: each term's, a split term's motor share before its virtual one.
const PARTS: [PartRow; Part::COUNT] = {
    let mut out = [(Term::NewRow, ("", ""), false); Part::COUNT];
    let (mut i, mut n) = (0, 0);
    while i < Term::COUNT {
        let t = Term::ALL[i];
        match Term::ROWS[i].sums {
            Sums::Whole(name, label) => out[n] = (t, (name, label), false),
            Sums::ByAction {
                motor,
                virtual_actions,
            } => {
                out[n] = (t, motor, false);
                n += 1;
                out[n] = (t, virtual_actions, true);
            }
        }
        (i, n) = (i + 1, n + 1);
    }
    out
};

/// The index in [`PARTS`] of each term's first part.
const FIRST_PART: [usize; Term::COUNT] = {
    let mut out = [0; Term::COUNT];
    let (mut i, mut n) = (0, 0);
    while i < Term::COUNT {
        out[i] = n;
        n += match Term::ROWS[i].sums {
            Sums::Whole(..) => 1,
            Sums::ByAction { .. } => 2,
        };
        i += 1;
    }
    out
};

impl Part {
    /// How many parts there are.
    pub const COUNT: usize = {
        let mut n = Term::COUNT;
        let mut i = 0;
        while i < Term::COUNT {
            if let Sums::ByAction { .. } = Term::ROWS[i].sums {
                n += 1;
            }
            i += 1;
        }
        n
    };

    /// Every part, in order.
    pub const ALL: [Part; Part::COUNT] = {
        let mut out = [Part(0); Part::COUNT];
        let mut i = 0;
        while i < Part::COUNT {
            out[i] = Part(i);
            i += 1;
        }
        out
    };

    /// The part of `term` that holds what it credited to `last`, the action before
    /// (the actuator term credits the action before the step's).
    pub fn of(term: Term, last: Option<ActionId>) -> Part {
        let first = FIRST_PART[term.index()];
        let split = matches!(Term::ROWS[term.index()].sums, Sums::ByAction { .. });
        let virtual_action = last.is_some_and(|a| a.group() == ActionGroup::Virtual);
        Part(first + usize::from(split && virtual_action))
    }

    /// Its position in [`Part::ALL`].
    pub fn index(self) -> usize {
        self.0
    }

    /// Its term.
    pub fn term(self) -> Term {
        PARTS[self.0].0
    }

    /// Its column in `metrics.csv`, also its field in the recording's episode message.
    pub fn column(self) -> &'static str {
        PARTS[self.0].1.0
    }

    /// Its label on the results page and in replay's summary.
    pub fn label(self) -> &'static str {
        PARTS[self.0].1.1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_names_each_term_once_and_in_order() {
        let names: Vec<&str> = Term::ALL.iter().map(|t| t.name()).collect();
        let expected = [
            "new_row",
            "actuator",
            "top_down",
            "curiosity",
            "penalty",
            "bonus",
            "reacquire",
        ];
        assert_eq!(names, expected);
        for (i, t) in Term::ALL.into_iter().enumerate() {
            assert_eq!(t.index(), i);
            assert_eq!(Term::from_name(t.name()), Some(t));
            assert!(!t.doc().is_empty() && !t.doc().starts_with(' '), "{t:?}");
        }
        assert_eq!(Term::from_name("tip"), None);
        let world: Vec<Term> = Judge::World.terms().collect();
        use Term::*;
        assert_eq!(world, [Actuator, TopDown, Penalty, Bonus, Reacquire]);
        assert!(!Reacquire.paid_in(crate::Stage::Three) && Reacquire.paid_in(crate::Stage::Four));
        assert!(Bonus.paid_in(crate::Stage::One));
        assert_eq!(
            Judge::Learner.terms().collect::<Vec<_>>(),
            [NewRow, Curiosity]
        );
    }

    #[test]
    fn the_parts_split_the_actuator_term_by_the_action_it_credits() {
        let columns: Vec<&str> = Part::ALL.iter().map(|p| p.column()).collect();
        let expected = [
            "r_new_row",
            "r_motor",
            "r_virtual",
            "r_top_down",
            "r_curiosity",
            "r_penalty",
            "r_bonus",
            "r_reacquire",
        ];
        assert_eq!(columns, expected);
        let fovea = ActionId::new(7);
        let head = ActionId::new(12);
        assert_eq!(Part::of(Term::Actuator, fovea).column(), "r_virtual");
        assert_eq!(Part::of(Term::Actuator, head).column(), "r_motor");
        assert_eq!(Part::of(Term::Actuator, None).column(), "r_motor");
        assert_eq!(Part::of(Term::Bonus, fovea).label(), "bonus");
        for t in Term::ALL {
            assert_eq!(Part::of(t, head).term(), t);
            assert_eq!(Part::of(t, fovea).term(), t);
        }
        for (i, p) in Part::ALL.into_iter().enumerate() {
            assert_eq!(p.index(), i);
        }
    }

    #[test]
    fn the_sums_add_the_terms_in_order() {
        let t = RewardTerms::from_array([1.0, 1.0, 0.0, 0.3, -10.0, 0.1, 0.0]);
        assert_eq!(t[Term::Curiosity], 0.3);
        let all = 1.0f32 + 1.0 + 0.0 + 0.3 + -10.0 + 0.1 + 0.0;
        assert_eq!(t.total().to_bits(), all.to_bits());
        let world = 1.0f32 + 0.0 + -10.0 + 0.1 + 0.0;
        assert_eq!(t.world().to_bits(), world.to_bits());
        assert_eq!(RewardTerms::from_array(t.to_array()), t);
        assert_eq!(
            format!("{t:?}"),
            "RewardTerms { new_row: 1.0, actuator: 1.0, top_down: 0.0, curiosity: 0.3, penalty: -10.0, bonus: 0.1, reacquire: 0.0 }"
        );
        let mut z = RewardTerms::default();
        z[Term::Penalty] = -0.0;
        assert_eq!(
            z.world().to_bits(),
            (0.0f32 + 0.0 + -0.0 + 0.0 + 0.0).to_bits()
        );
    }
}
