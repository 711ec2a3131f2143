//! The world as an environment for an outside learner: the simulator, attention and
//! the [`Task`] (an action's effect, the world's reward terms, the episode's end),
//! stepped exactly as the lockstep graph steps them, with the learner left out. A
//! learner stepped against it with the run's seeds gives the run's bits.

use crate::hosting::agent::world_seed;
use crate::hosting::registry;
use crate::running::truth::ground_truth;
use crate::store::InputError;
use crate::store::Result;
use crate::store::config::StageConfig;
use marta_cognition::codelet::{observation, write_decision};
use marta_cognition::{ActionId, Judgement, Task};
use marta_runtime::Actor;
use marta_runtime::CodeletError;
use marta_runtime::messages::{Body, Frame, Message, Salience};
use marta_runtime::ring::{self, Ring, SimStep};
use marta_sim::codelet::SimCodelet;
use marta_sim::{WorldBatch, WorldIo};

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

/// One world's environment without its simulator: the ring of the graph's codelets
/// but the sim and cognition (attention, built by the registry), the task that takes
/// cognition's place for the outside learner, and the episode's phase. [`Env`] steps
/// it with its own sim codelet, [`EnvBatch`] with a batch of worlds.
pub struct EnvLane {
    cfg: StageConfig,
    ring: Ring,
    task: Task,
    episode: u32,
    phase: Phase,
    last: Judgement,
}

/// The lane's ring: the codelets between the sim (stepped by the caller) and
/// cognition (the outside learner's place), each triggered by what the sim or one
/// before it writes; nothing that only records.
fn lane_ring(cfg: &StageConfig) -> Result<Ring> {
    let mut written = Actor::Sim.spec().outputs.to_vec();
    let mut actors = Vec::new();
    for a in Actor::codelets(false) {
        if matches!(a, Actor::Sim | Actor::Cognition) || !written.contains(&a.spec().trigger) {
            continue;
        }
        written.extend(a.spec().outputs);
        actors.push(a);
    }
    registry::ring(&actors, &mut registry::Build::new(cfg))
}

impl EnvLane {
    fn new(cfg: &StageConfig) -> Result<Self> {
        Ok(Self {
            cfg: cfg.clone(),
            ring: lane_ring(cfg)?,
            task: Task::new(&cfg.cognition, cfg.stage),
            episode: 0,
            phase: Phase::Idle,
            last: Judgement {
                step: 0,
                terms: Default::default(),
                end: None,
                sighting: Default::default(),
                reappeared: false,
            },
        })
    }

    /// Sets up `episode` (the one after the last when `None`): the sim's next command
    /// begins it with the world seed a run gives it.
    fn begin(&mut self, episode: Option<u32>) -> Result<()> {
        self.check(&Move::Reset(episode))?;
        let episode = episode.unwrap_or(self.episode.saturating_add(1));
        self.episode = episode;
        self.ring.begin(episode, world_seed(&self.cfg, episode));
        self.task.begin_episode();
        Ok(())
    }

    /// Whether `m` can be made now; why not, if not.
    fn check(&self, m: &Move) -> Result<(), InputError> {
        let refuse = |why: String| Err(InputError(why));
        let action = match *m {
            Move::Reset(Some(0)) => return refuse("episodes count from 1".into()),
            Move::Reset(_) => return Ok(()),
            Move::Act(a) => a,
        };
        match self.phase {
            Phase::Idle => return refuse("step before reset".into()),
            Phase::Ended => return refuse("the episode has ended: reset begins the next".into()),
            Phase::Running => {}
        }
        if action.index() >= self.cfg.stage.actions() {
            return refuse(format!(
                "action id {action} is not one of stage {}'s {} actions",
                self.cfg.stage,
                self.cfg.stage.actions()
            ));
        }
        Ok(())
    }

    /// Checks `action` and writes its command for the sim.
    fn act(&mut self, action: ActionId) -> Result<()> {
        self.check(&Move::Act(action))?;
        let s = self.ring.slots_mut();
        let obs = observation(&s.salience, &s.body).map_err(CodeletError::from)?;
        let decision = self.task.apply(action, obs.winner);
        write_decision(Some(&decision), &mut s.command, &mut s.control);
        let (episode, step) = (s.salience.header.episode, s.salience.header.step);
        s.command.stamp(episode, step);
        s.control.stamp(episode, step);
        Ok(())
    }

    /// The sim's input and outputs.
    fn sim_io(&mut self) -> WorldIo<'_> {
        self.ring.sim_io()
    }

    /// Attention on the new frame (the ring's step), then the task's judgement of it.
    fn observe(&mut self) -> Result<Judgement> {
        self.ring.call_all()?;
        let s = self.ring.slots();
        let obs = observation(&s.salience, &s.body).map_err(CodeletError::from)?;
        self.last = self.task.judge(&obs);
        self.phase = if self.last.end.is_some() {
            Phase::Ended
        } else {
            Phase::Running
        };
        Ok(self.last)
    }

    /// The configuration.
    pub fn config(&self) -> &StageConfig {
        &self.cfg
    }

    /// Sets the run's seed: the episodes that follow are the episodes of a run with it.
    pub fn set_seed(&mut self, seed: u64) {
        self.cfg.training.seed = seed;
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
        &self.ring.slots().frame
    }

    /// The current body.
    pub fn body(&self) -> &Body {
        &self.ring.slots().body
    }

    /// Attention's output on the current frame.
    pub fn salience(&self) -> &Salience {
        &self.ring.slots().salience
    }

    /// The task (fovea, emphasis, goals).
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// The learner's state now: the salience map's view bits, and stage 4's trace bits
    /// above them.
    pub fn state(&self) -> u32 {
        let view = marta_cognition::state::encode(&self.ring.slots().salience.salience);
        u32::from(view) | self.task.trace_bits()
    }

    /// Ground truth: whether the Pioneer is in view, and whether it lies under the
    /// winner's cell.
    pub fn on_target(&self) -> Result<(bool, bool)> {
        let s = self.ring.slots();
        Ok(ground_truth(&s.frame, &s.salience)?)
    }
}

/// The simulator, attention and the task of one stage, for one episode at a time.
pub struct Env {
    sim: SimStep<SimCodelet>,
    lane: EnvLane,
}

impl Env {
    /// The environment of `cfg` (validated here).
    pub fn new(cfg: &StageConfig) -> Result<Self> {
        cfg.validate().map_err(crate::store::AppError::bad_input)?;
        Ok(Self {
            sim: registry::sim(cfg)?,
            lane: EnvLane::new(cfg)?,
        })
    }

    /// Begins `episode` (1-based; the one after the last when `None`) with the world
    /// seed a run gives it, and judges its first observation.
    pub fn reset(&mut self, episode: Option<u32>) -> Result<Judgement> {
        self.lane.begin(episode)?;
        self.simulate()
    }

    /// Takes `action` (of this stage) and judges what follows.
    pub fn step(&mut self, action: ActionId) -> Result<Judgement> {
        self.lane.act(action)?;
        self.simulate()
    }

    fn simulate(&mut self) -> Result<Judgement> {
        ring::call(&mut self.sim, self.lane.ring.slots_mut())?;
        self.lane.observe()
    }

    /// The renderer's backend (`gl` or `vulkan`).
    pub fn backend(&self) -> String {
        self.sim.0.renderer().backend_name()
    }

    /// Sets the run's seed: the episodes that follow are the episodes of a run with it.
    pub fn set_seed(&mut self, seed: u64) {
        self.lane.set_seed(seed);
    }
}

impl std::ops::Deref for Env {
    type Target = EnvLane;
    fn deref(&self) -> &EnvLane {
        &self.lane
    }
}

/// What one world of a batch does at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Move {
    /// Begin the episode after the last (or this one).
    Reset(Option<u32>),
    /// Take this action.
    Act(ActionId),
}

/// N environments of one camera, their worlds stepped together by one
/// [`WorldBatch`]; world k has the bits an [`Env`] of its config gives alone.
pub struct EnvBatch {
    worlds: WorldBatch,
    lanes: Vec<EnvLane>,
}

impl EnvBatch {
    /// One environment per config (validated here; one camera for all).
    pub fn new(cfgs: &[StageConfig]) -> Result<Self> {
        for c in cfgs {
            c.validate().map_err(crate::store::AppError::bad_input)?;
        }
        let worlds = crate::running::batch::world_batch(cfgs.iter())?;
        let lanes = cfgs.iter().map(EnvLane::new).collect::<Result<_>>()?;
        Ok(Self { worlds, lanes })
    }

    /// The environments.
    pub fn lanes(&self) -> &[EnvLane] {
        &self.lanes
    }

    /// The environments, to change their seeds.
    pub fn lanes_mut(&mut self) -> &mut [EnvLane] {
        &mut self.lanes
    }

    /// The renderer's backend (`gl` or `vulkan`).
    pub fn backend(&self) -> String {
        self.worlds.renderer().backend_name()
    }

    /// Moves every world (one move each), steps the worlds together and judges each.
    /// A bad move leaves every world as it was.
    pub fn step(&mut self, moves: &[Move]) -> Result<Vec<Judgement>> {
        if moves.len() != self.lanes.len() {
            return Err(crate::store::InputError(format!(
                "{} moves for {} worlds",
                moves.len(),
                self.lanes.len()
            ))
            .into());
        }
        for (k, (lane, m)) in self.lanes.iter().zip(moves).enumerate() {
            lane.check(m)
                .map_err(|e| crate::store::InputError(format!("world {k}: {e}")))?;
        }
        for (lane, m) in self.lanes.iter_mut().zip(moves) {
            match *m {
                Move::Reset(e) => lane.begin(e)?,
                Move::Act(a) => lane.act(a)?,
            }
        }
        let mut io: Vec<_> = self.lanes.iter_mut().map(|l| Some(l.sim_io())).collect();
        self.worlds.process(&mut io)?;
        drop(io);
        crate::running::batch::each_mut(&mut self.lanes, EnvLane::observe)
    }
}
