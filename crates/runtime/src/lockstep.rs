//! The lockstep clock with direct calls (the `inproc` transport): each step waits for
//! the command, so a run is deterministic. sim → Frame → attention → Salience →
//! cognition → Command (+ AttentionControl, StepLog) → sim.

use crate::codelet::{Codelet, CodeletError};
use crate::messages::*;

/// The sim codelet's shape: a command in, a frame out.
pub trait SimCodelet: for<'a> Codelet<Input<'a> = &'a Command, Output<'a> = &'a mut Frame> {}
impl<T> SimCodelet for T where
    T: for<'a> Codelet<Input<'a> = &'a Command, Output<'a> = &'a mut Frame>
{
}

/// The attention codelet's shape: a frame and the control in, salience out.
pub trait AttentionCodelet:
    for<'a> Codelet<Input<'a> = (&'a Frame, &'a AttentionControl), Output<'a> = &'a mut Salience>
{
}
impl<T> AttentionCodelet for T where
    T: for<'a> Codelet<
            Input<'a> = (&'a Frame, &'a AttentionControl),
            Output<'a> = &'a mut Salience,
        >
{
}

/// The cognition codelet's shape: salience in; command, control and log out.
pub trait CognitionCodelet:
    for<'a> Codelet<
        Input<'a> = &'a Salience,
        Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog),
    >
{
}
impl<T> CognitionCodelet for T where
    T: for<'a> Codelet<
            Input<'a> = &'a Salience,
            Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog),
        >
{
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
    /// How it ended (see [`StepLog::end`]).
    pub end: u32,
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
            end: 0,
        }
    }

    /// Accounts one step's log; returns whether the episode ended with it.
    pub fn add(&mut self, log: &StepLog) -> bool {
        self.reward += log.reward.iter().sum::<f32>();
        self.new_rows += log.new_row;
        self.epsilon = log.epsilon;
        if log.end != 0 {
            self.end = log.end;
            return true;
        }
        self.steps += 1;
        false
    }
}

/// The three codelets and the messages between them, called directly.
pub struct Lockstep<S, A, C> {
    /// The simulator codelet.
    pub sim: S,
    /// The attention codelet.
    pub attention: A,
    /// The cognition codelet.
    pub cognition: C,
    frame: Box<Frame>,
    salience: Box<Salience>,
    command: Box<Command>,
    control: Box<AttentionControl>,
    log: Box<StepLog>,
}

impl<S: SimCodelet, A: AttentionCodelet, C: CognitionCodelet> Lockstep<S, A, C> {
    /// Wires the codelets.
    pub fn new(sim: S, attention: A, cognition: C) -> Self {
        let mut control = AttentionControl::boxed();
        control.stamp(0, 0);
        control.goal_region = 4;
        control.fovea = 4;
        control.goal_distance = 1.0;
        Self {
            sim,
            attention,
            cognition,
            frame: Frame::boxed(),
            salience: Salience::boxed(),
            command: Command::boxed(),
            control,
            log: StepLog::boxed(),
        }
    }

    /// Runs one episode; `on_step` sees every step's log, frame and salience.
    pub fn run_episode(
        &mut self,
        episode: u32,
        seed: u64,
        mut on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<EpisodeSummary, CodeletError> {
        self.command.stamp(episode, 0);
        self.command.kind = command_kind::RESET;
        self.command.seed = seed;
        self.control.emphasis = 0;
        self.sim.process(&self.command, &mut self.frame)?;
        let mut summary = EpisodeSummary {
            episode,
            steps: 0,
            reward: 0.0,
            new_rows: 0,
            epsilon: 0.0,
            end: 0,
        };
        loop {
            self.attention
                .process((&self.frame, &self.control), &mut self.salience)?;
            self.cognition.process(
                &self.salience,
                (&mut self.command, &mut self.control, &mut self.log),
            )?;
            let log = &*self.log;
            on_step(log, &self.frame, &self.salience);
            summary.reward += log.reward.iter().sum::<f32>();
            summary.new_rows += log.new_row;
            summary.epsilon = log.epsilon;
            if log.end != 0 {
                summary.end = log.end;
                return Ok(summary);
            }
            summary.steps += 1;
            self.sim.process(&self.command, &mut self.frame)?;
        }
    }
}
