//! The world as an environment for an outside learner: the simulator, attention and
//! the [`Task`] (an action's effect, the world's reward terms, the episode's end),
//! stepped exactly as the lockstep graph steps them, with the learner left out. A
//! learner stepped against it with the run's seeds gives the run's bits.

use crate::config::StageConfig;
use crate::train::world_seed;
use crate::validate::ground_truth;
use anyhow::{Result, bail};
use marta_attention::codelet::AttentionCodelet;
use marta_cognition::codelet::{observation, write_decision};
use marta_cognition::{ActionId, Judgement, Task};
use marta_runtime::messages::{AttentionControl, Body, Command, Frame, Message, Salience};
use marta_runtime::{Codelet, CodeletError};
use marta_sim::codelet::SimCodelet;

/// The state of the current episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// No episode yet: `reset` first.
    Idle,
    /// Running; the next `step` takes an action.
    Running,
    /// Ended: `reset` begins the next.
    Ended,
}

/// The simulator, attention and the task of one stage, for one episode at a time.
pub struct Env {
    cfg: StageConfig,
    sim: SimCodelet,
    attention: AttentionCodelet,
    task: Task,
    frame: Box<Frame>,
    body: Box<Body>,
    salience: Box<Salience>,
    command: Box<Command>,
    control: Box<AttentionControl>,
    episode: u32,
    phase: Phase,
    last: Judgement,
}

impl Env {
    /// The environment of `cfg` (validated here).
    pub fn new(cfg: &StageConfig) -> Result<Self> {
        cfg.validate()
            .map_err(|e| crate::InputError(e.to_string()))?;
        Ok(Self {
            cfg: cfg.clone(),
            sim: SimCodelet::new(&cfg.sim())?,
            attention: AttentionCodelet::new(&cfg.attention)?,
            task: Task::new(&cfg.cognition),
            frame: Frame::boxed(),
            body: Body::boxed(),
            salience: Salience::boxed(),
            command: Command::boxed(),
            control: AttentionControl::boxed(),
            episode: 0,
            phase: Phase::Idle,
            last: Judgement {
                step: 0,
                terms: Default::default(),
                end: None,
            },
        })
    }

    /// The configuration.
    pub fn config(&self) -> &StageConfig {
        &self.cfg
    }

    /// Sets the run's seed: the episodes that follow are the episodes of a run with it.
    pub fn set_seed(&mut self, seed: u64) {
        self.cfg.training.seed = seed;
    }

    /// Begins `episode` (1-based; the one after the last when `None`) with the world
    /// seed a run gives it, and judges its first observation.
    pub fn reset(&mut self, episode: Option<u32>) -> Result<Judgement> {
        let episode = episode.unwrap_or(self.episode.saturating_add(1));
        if episode == 0 {
            bail!(crate::InputError("episodes count from 1".into()));
        }
        self.episode = episode;
        *self.command = Command::begin(episode, world_seed(&self.cfg, episode));
        *self.control = AttentionControl::initial(episode, self.cfg.cognition.goal_distance);
        self.task.begin_episode();
        self.sim
            .process(&self.command, (&mut self.frame, &mut self.body))?;
        self.observe()
    }

    /// Takes `action` (of this stage) and judges what follows.
    pub fn step(&mut self, action: ActionId) -> Result<Judgement> {
        match self.phase {
            Phase::Idle => bail!(crate::InputError("step before reset".into())),
            Phase::Ended => bail!(crate::InputError(
                "the episode has ended: reset begins the next".into()
            )),
            Phase::Running => {}
        }
        if action.index() >= self.cfg.stage.actions() {
            bail!(crate::InputError(format!(
                "action id {action} is not one of stage {}'s {} actions",
                self.cfg.stage,
                self.cfg.stage.actions()
            )));
        }
        let obs = observation(&self.salience, &self.body).map_err(CodeletError::from)?;
        let decision = self.task.apply(action, obs.winner);
        write_decision(Some(&decision), &mut self.command, &mut self.control);
        let (episode, step) = (self.salience.header.episode, self.salience.header.step);
        self.command.stamp(episode, step);
        self.control.stamp(episode, step);
        self.sim
            .process(&self.command, (&mut self.frame, &mut self.body))?;
        self.observe()
    }

    /// Attention on the new frame, then the task's judgement of it.
    fn observe(&mut self) -> Result<Judgement> {
        self.attention
            .process((&self.frame, &self.control), &mut self.salience)?;
        let obs = observation(&self.salience, &self.body).map_err(CodeletError::from)?;
        self.last = self.task.judge(&obs);
        self.phase = if self.last.end.is_some() {
            Phase::Ended
        } else {
            Phase::Running
        };
        Ok(self.last)
    }

    /// The renderer's backend (`gl` or `vulkan`).
    pub fn backend(&self) -> String {
        self.sim.renderer().backend_name()
    }

    /// The episode now (1-based; 0 before the first reset).
    pub fn episode(&self) -> u32 {
        self.episode
    }

    /// The last judgement.
    pub fn judgement(&self) -> &Judgement {
        &self.last
    }

    /// The current frame.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// The current body.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// Attention's output on the current frame.
    pub fn salience(&self) -> &Salience {
        &self.salience
    }

    /// The task (fovea, emphasis, goals).
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// Ground truth: whether the Pioneer is in view, and whether it lies under the
    /// winner's cell.
    pub fn on_target(&self) -> Result<(bool, bool)> {
        Ok(ground_truth(&self.frame, &self.salience)?)
    }
}
