//! The lockstep clock with direct calls (the `inproc` transport): the graph's ring
//! sim → Frame → attention → Salience (+ Body) → cognition → Command (+
//! AttentionControl, StepLog) → sim, called in that order, so a run is deterministic.
//! The codelet shapes here are the graph's edges in types.

use crate::codelet::{Codelet, CodeletError};
use crate::messages::*;
use marta_vocab::{ActionGroup, ActionId, Choice, Emphasis, EpisodeEnd, Goals, JointLimit, Region};

/// The sim actor's codelet shape: a command in, a frame and the body out.
pub trait SimActor:
    for<'a> Codelet<Input<'a> = &'a Command, Output<'a> = (&'a mut Frame, &'a mut Body)>
{
}
impl<T> SimActor for T where
    T: for<'a> Codelet<Input<'a> = &'a Command, Output<'a> = (&'a mut Frame, &'a mut Body)>
{
}

/// The attention actor's codelet shape: a frame and the control in, salience out.
pub trait AttentionActor:
    for<'a> Codelet<Input<'a> = (&'a Frame, &'a AttentionControl), Output<'a> = &'a mut Salience>
{
}
impl<T> AttentionActor for T where
    T: for<'a> Codelet<
            Input<'a> = (&'a Frame, &'a AttentionControl),
            Output<'a> = &'a mut Salience,
        >
{
}

/// The cognition actor's codelet shape: salience and the body in; command, control and log
/// out.
pub trait CognitionActor:
    for<'a> Codelet<
        Input<'a> = (&'a Salience, &'a Body),
        Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog),
    >
{
}
impl<T> CognitionActor for T where
    T: for<'a> Codelet<
            Input<'a> = (&'a Salience, &'a Body),
            Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog),
        >
{
}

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

/// Attention, cognition and the messages of the ring, for a sim stepped elsewhere:
/// by a [`Lockstep`] alone, or with other worlds in a batch. One episode is
/// [`Mind::begin`], then the sim on [`Mind::sim_io`] and [`Mind::think`] in turn until
/// `think` returns the summary.
pub struct Mind<A, C> {
    /// The attention codelet.
    pub attention: A,
    /// The cognition codelet.
    pub cognition: C,
    goal_distance: f32,
    frame: Box<Frame>,
    body: Box<Body>,
    salience: Box<Salience>,
    command: Box<Command>,
    control: Box<AttentionControl>,
    log: Box<StepLog>,
    summary: EpisodeSummary,
}

impl<A: AttentionActor, C: CognitionActor> Mind<A, C> {
    /// Wires the codelets; `goal_distance` goes into the step-0 control.
    pub fn new(attention: A, cognition: C, goal_distance: f32) -> Self {
        Self {
            attention,
            cognition,
            goal_distance,
            frame: Frame::boxed(),
            body: Body::boxed(),
            salience: Salience::boxed(),
            command: Command::boxed(),
            control: AttentionControl::boxed(),
            log: StepLog::boxed(),
            summary: EpisodeSummary::new(0),
        }
    }

    /// Sets up `episode`: the sim's next command begins it with the world seed `seed`.
    pub fn begin(&mut self, episode: u32, seed: u64) {
        *self.command = Command::begin(episode, seed);
        *self.control = AttentionControl::initial(episode, self.goal_distance);
        self.summary = EpisodeSummary::new(episode);
    }

    /// The sim's input (the command) and outputs (the frame and the body).
    pub fn sim_io(&mut self) -> (&Command, &mut Frame, &mut Body) {
        (&self.command, &mut self.frame, &mut self.body)
    }

    /// After the sim: attention, then cognition, then `on_step` with the step's log,
    /// frame and salience; the episode's summary when it ended with this step.
    pub fn think(
        &mut self,
        mut on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<Option<EpisodeSummary>, CodeletError> {
        self.attention
            .process((&self.frame, &self.control), &mut self.salience)?;
        self.cognition.process(
            (&self.salience, &self.body),
            (&mut self.command, &mut self.control, &mut self.log),
        )?;
        on_step(&self.log, &self.frame, &self.salience);
        Ok(self.summary.add(&self.log)?.then_some(self.summary))
    }
}

/// The three codelets and the messages between them, called directly.
pub struct Lockstep<S, A, C> {
    /// The simulator codelet.
    pub sim: S,
    /// Attention, cognition and the messages.
    pub mind: Mind<A, C>,
}

impl<S: SimActor, A: AttentionActor, C: CognitionActor> Lockstep<S, A, C> {
    /// Wires the codelets; `goal_distance` goes into the step-0 control.
    pub fn new(sim: S, attention: A, cognition: C, goal_distance: f32) -> Self {
        Self {
            sim,
            mind: Mind::new(attention, cognition, goal_distance),
        }
    }

    /// Runs one episode; `on_step` sees every step's log, frame and salience.
    pub fn run_episode(
        &mut self,
        episode: u32,
        seed: u64,
        mut on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<EpisodeSummary, CodeletError> {
        self.mind.begin(episode, seed);
        loop {
            let (command, frame, body) = self.mind.sim_io();
            self.sim.process(command, (frame, body))?;
            if let Some(summary) = self.mind.think(&mut on_step)? {
                return Ok(summary);
            }
        }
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
