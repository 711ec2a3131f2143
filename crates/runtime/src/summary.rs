//! How an episode went, accounted step by step from the step logs: what the
//! launcher, the trainers and the metrics file read.

use crate::messages::*;
use marta_vocab::{
    ActionId, Choice, Emphasis, EpisodeEnd, Goals, JointLimit, Part, Region, RewardTerms, Term,
};

/// An episode's reward by [`Part`]: each term summed on its own, a split term (the
/// actuator's) by the kind of action it credited.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeTerms([f32; Part::COUNT]);

impl std::ops::Index<Part> for EpisodeTerms {
    type Output = f32;
    fn index(&self, p: Part) -> &f32 {
        &self.0[p.index()]
    }
}

impl std::ops::IndexMut<Part> for EpisodeTerms {
    fn index_mut(&mut self, p: Part) -> &mut f32 {
        &mut self.0[p.index()]
    }
}

impl EpisodeTerms {
    /// Adds one step's `terms`, which credit `last`, the action before the step's.
    pub fn add(&mut self, terms: &RewardTerms, last: Option<ActionId>) {
        for t in Term::ALL {
            self[Part::of(t, last)] += terms[t];
        }
    }
}

/// How an episode went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSummary {
    /// Episode, 1-based.
    pub episode: u32,
    /// Actions taken.
    pub steps: u32,
    /// Sum of the rewards.
    pub reward: f32,
    /// New procedural-memory rows.
    pub new_rows: u32,
    /// Mean ε.
    pub epsilon: f32,
    /// How it ended (`None` while it runs).
    pub end: Option<EpisodeEnd>,
    /// Choices made: explore, exploit, curious.
    pub choices: [u32; 3],
    /// Actions taken, by id − 1 (the 17 of the paper's figure, then stage 4's).
    pub actions: [u32; ActionId::MAX as usize],
    /// Reward by term.
    pub terms: EpisodeTerms,
    /// The last action taken (none before the first).
    pub last_action: Option<ActionId>,
    /// The joint limit the body reported at the end (episodes that ended on a limit).
    pub limit: Option<JointLimit>,
    /// The emphasis in force at the end.
    pub emphasis: Option<Emphasis>,
    /// Volition's goals at the end.
    pub goals: Goals,
    /// Times the Pioneer came out from behind a screen (stage 4).
    pub reappeared: u32,
}

impl EpisodeSummary {
    /// An empty summary of `episode`.
    pub fn new(episode: u32) -> Self {
        Self {
            episode,
            steps: 0,
            reward: 0.0,
            new_rows: 0,
            epsilon: 0.0,
            end: None,
            choices: [0; 3],
            actions: [0; ActionId::MAX as usize],
            terms: EpisodeTerms::default(),
            last_action: None,
            limit: None,
            emphasis: None,
            goals: Goals {
                color: [0.0; 3],
                distance: 0.0,
                region: Region::Centre,
            },
            reappeared: 0,
        }
    }

    /// Accounts one step's log; returns whether the episode ended with it.
    pub fn add(&mut self, log: &StepLog) -> Result<bool, MessageError> {
        const NAME: &str = StepLog::NAME;
        self.reward += log.reward_total();
        self.new_rows += log.new_row;
        self.reappeared += u32::from(log.reappeared());
        self.epsilon = log.epsilon;
        self.terms.add(&log.terms(), self.last_action);
        self.limit = optional::<JointLimit>(NAME, "limit", log.limit)?;
        self.emphasis = optional::<Emphasis>(NAME, "emphasis", log.emphasis)?;
        self.goals = log.goals()?;
        if let Some(end) = log.end()? {
            self.end = Some(end);
            return Ok(true);
        }
        if let Some(c) = optional::<Choice>(NAME, "choice", log.choice)? {
            self.choices[c as usize] += 1;
        }
        let action = code::<ActionId>(NAME, "action", log.action)?;
        self.actions[action.index()] += 1;
        self.last_action = Some(action);
        self.steps += 1;
        Ok(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_counts_each_action_taken() {
        let mut log = StepLog::boxed();
        let mut s = EpisodeSummary::new(1);
        for a in [3, 3, 12, 1] {
            log.action = a;
            assert!(!s.add(&log).unwrap());
        }
        log.action = 0;
        log.end = EpisodeEnd::MaxSteps as u32;
        assert!(s.add(&log).unwrap());
        assert_eq!(s.steps, 4);
        let mut expected = [0; ActionId::MAX as usize];
        (expected[0], expected[2], expected[11]) = (1, 2, 1);
        assert_eq!(s.actions, expected);
    }

    #[test]
    fn the_actuator_term_is_summed_by_the_kind_of_action_it_credits() {
        let mut log = StepLog::boxed();
        let mut s = EpisodeSummary::new(1);
        let mut terms = RewardTerms::default();
        (terms[Term::Actuator], terms[Term::Bonus]) = (1.0, 0.5);
        log.reward = terms.to_array();
        // Each step's terms credit the action before: none, the fovea's 7, the head's 2.
        for a in [7, 2, 2] {
            log.action = a;
            assert!(!s.add(&log).unwrap());
        }
        let part = |c: &str| Part::ALL.into_iter().find(|p| p.column() == c).unwrap();
        assert_eq!(s.terms[part("r_motor")], 2.0);
        assert_eq!(s.terms[part("r_virtual")], 1.0);
        assert_eq!(s.terms[part("r_bonus")], 1.5);
        assert_eq!(s.reward, 4.5);
    }
}
