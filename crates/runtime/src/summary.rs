//! How an episode went, accounted step by step from the step logs: what the
//! launcher, the trainers and the metrics file read.

use crate::messages::*;
use marta_vocab::{ActionGroup, ActionId, Choice, Emphasis, EpisodeEnd, Goals, JointLimit, Region};

/// An episode's reward by term, the actuator term split by the kind of action it
/// credited.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeTerms {
    /// New procedural-memory rows.
    pub new_row: f32,
    /// The actuator term after a motor action (1–10).
    pub motor: f32,
    /// The actuator term after a virtual action (11–17).
    pub virtual_actions: f32,
    /// The top-down term.
    pub top_down: f32,
    /// The curiosity term.
    pub curiosity: f32,
    /// The penalty.
    pub penalty: f32,
    /// The fixed rewards (every step, each attentional action), 0 by default.
    pub bonus: f32,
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
    /// Actions taken, by id − 1 (the 17 of the paper's figure).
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
        }
    }

    /// Accounts one step's log; returns whether the episode ended with it.
    pub fn add(&mut self, log: &StepLog) -> Result<bool, MessageError> {
        const NAME: &str = StepLog::NAME;
        self.reward += log.reward_total();
        self.new_rows += log.new_row;
        self.epsilon = log.epsilon;
        // The actuator term credits the action before this step's.
        let virtual_action = self
            .last_action
            .is_some_and(|a| a.group() == ActionGroup::Virtual);
        let t = log.terms();
        let terms = &mut self.terms;
        terms.new_row += t.new_row;
        if virtual_action {
            terms.virtual_actions += t.actuator;
        } else {
            terms.motor += t.actuator;
        }
        terms.top_down += t.top_down;
        terms.curiosity += t.curiosity;
        terms.penalty += t.penalty;
        terms.bonus += t.bonus;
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
}
