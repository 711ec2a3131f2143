//! The actors' registry, beside the graph: each codelet of the graph built as its
//! ring [`Step`] from a stage config. Every transport builds its actors here: the
//! in-process ring, the threads and the processes (one node each), the batch's lanes
//! and the Gym lanes. Adding an actor is its graph row, its step and one line here.

use crate::hosting::agent::empty_memory;
use crate::store::config::StageConfig;
use crate::store::{AppError, Result};
use marta_attention::codelet::AttentionCodelet;
use marta_cognition::codelet::CognitionCodelet;
use marta_cognition::{Cognition, Memory, Mode};
use marta_runtime::Actor;
use marta_runtime::ring::{
    AttentionStep, CognitionStep, EpisodeEndHook, FrameStore, RecordStep, Ring, SimStep, Step,
    StepSink,
};
use marta_sim::codelet::SimCodelet;

/// What the actors of a run are built from: the stage config and what only some
/// actors take (cognition's memory, mode and episode-end hook; the recorder's sink).
pub struct Build<'a> {
    /// The stage config.
    pub cfg: &'a StageConfig,
    /// Cognition: the memory it starts from (none: an empty one of the stage's learner).
    pub memory: Option<Memory>,
    /// Cognition: training or frozen.
    pub mode: Mode,
    /// Cognition: called at every episode's end (a node's checkpoint).
    pub on_end: Option<EpisodeEndHook<CognitionCodelet>>,
    /// The recorder: where its steps go.
    pub sink: Option<Box<dyn StepSink + Send + Sync>>,
}

impl<'a> Build<'a> {
    /// The actors of `cfg`, cognition training from an empty memory, nothing recorded.
    pub fn new(cfg: &'a StageConfig) -> Self {
        Self {
            cfg,
            memory: None,
            mode: Mode::Train,
            on_end: None,
            sink: None,
        }
    }

    /// With cognition starting from `memory` in `mode`.
    pub fn with_memory(mut self, memory: impl Into<Memory>, mode: Mode) -> Self {
        self.memory = Some(memory.into());
        self.mode = mode;
        self
    }
}

/// The sim of `cfg`.
pub fn sim(cfg: &StageConfig) -> Result<SimStep<SimCodelet>> {
    Ok(SimStep(SimCodelet::new(&cfg.sim())?))
}

/// Attention of `cfg`, with the goal distance of its step-0 control.
pub fn attention(cfg: &StageConfig) -> Result<AttentionStep<AttentionCodelet>> {
    Ok(AttentionStep {
        codelet: AttentionCodelet::new(&cfg.attention)?,
        goal_distance: cfg.cognition.goal_distance,
    })
}

/// Cognition of `b`'s config, with `b`'s memory, mode and hook (taken).
pub fn cognition(b: &mut Build<'_>) -> Result<CognitionStep<CognitionCodelet>> {
    let cfg = b.cfg;
    let memory = b.memory.take().unwrap_or_else(|| empty_memory(cfg));
    let cognition = Cognition::new(&cfg.cognition, cfg.stage, memory, b.mode)?;
    Ok(CognitionStep {
        codelet: CognitionCodelet::new(cognition, cfg.training.episodes, cfg.training.seed),
        on_end: b.on_end.take(),
    })
}

/// `actor`'s step, for slots that keep their frame in `F`: the registry's one table.
pub fn step<F: FrameStore>(actor: Actor, b: &mut Build<'_>) -> Result<Box<dyn Step<F>>> {
    Ok(match actor {
        Actor::Sim => Box::new(sim(b.cfg)?),
        Actor::Attention => Box::new(attention(b.cfg)?),
        Actor::Cognition => Box::new(cognition(b)?),
        Actor::Recorder => Box::new(RecordStep(b.sink.take().ok_or_else(|| {
            AppError::Failed("the recorder was built without its sink".to_string())
        })?)),
        Actor::Launcher => {
            return Err(AppError::Failed(
                "the launcher is not an actor process".to_string(),
            ));
        }
    })
}

/// A ring of `actors`, built from `b`, in the graph's order.
pub fn ring(actors: &[Actor], b: &mut Build<'_>) -> Result<Ring> {
    let steps = actors
        .iter()
        .map(|&a| step(a, b))
        .collect::<Result<Vec<_>>>()?;
    Ok(Ring::new(steps)?)
}

/// The memory of the ring's cognition.
pub fn memory(ring: &Ring) -> Result<&Memory> {
    ring.find::<CognitionStep<CognitionCodelet>>()
        .map(|c| c.codelet.cognition().memory())
        .ok_or_else(|| AppError::Failed("the ring has no cognition".to_string()))
}

/// The renderer of the ring's sim.
pub fn renderer(ring: &Ring) -> Result<&marta_sim::Renderer> {
    ring.find::<SimStep<SimCodelet>>()
        .map(|s| s.0.renderer())
        .ok_or_else(|| AppError::Failed("the ring has no sim".to_string()))
}
