//! The ring, composed once: each codelet as a [`Step`] over the ring's [`Slots`] (its
//! graph row's trigger and partners in, its outputs out), and the pairing rule that
//! fills a step's partner inputs. Every transport runs these same steps:
//!
//! - direct calls ([`Ring`]) call them in the graph's order over one set of slots, so
//!   nothing is copied; a ring without the sim is the agent of a world stepped
//!   elsewhere (a batch's, a vector environment's);
//! - the iceoryx2 nodes ([`crate::node`]) receive a step's trigger and partners into
//!   their own slots, call the same step and publish what it names.
//!
//! A step is a trait object, so a ring and a node hold whichever codelets the
//! application's registry built, without naming them.

use crate::codelet::{AttentionActor, BoxError, CodeletError, CognitionActor, SimActor};
use crate::graph::{Actor, Pairing, Topic};
use crate::messages::*;
use crate::summary::EpisodeSummary;
pub use crate::topics::{FrameStore, Slot, Slots};
use std::any::Any;

/// What a step leaves for the runner to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Done {
    /// The topics to publish from the slots, in order.
    pub publish: &'static [Topic],
    /// The episode whose kept files are now final (the recorder, at an episode's end).
    pub settled: Option<u32>,
    /// The episode ended with this step (cognition).
    pub ended: bool,
}

impl Done {
    /// Publish `topics`, nothing else.
    pub const fn publish(topics: &'static [Topic]) -> Self {
        Self {
            publish: topics,
            settled: None,
            ended: false,
        }
    }
}

/// One actor of the graph as the ring runs it: its codelet, reading the slots of its
/// row's trigger and partners and writing the slots of its outputs. `F` is where the
/// slots keep the frame (see [`FrameStore`]).
pub trait Step<F: FrameStore = Box<Frame>>: Any + Send + Sync {
    /// Its row in the graph.
    fn actor(&self) -> Actor;
    /// Processes the step whose inputs are in `slots`.
    fn step(&mut self, slots: &mut Slots<F>) -> Result<Done, StepError>;
    /// Writes the value a previous-step partner `topic` has at the first step of
    /// `episode`, when nothing was sent yet.
    fn initial(&self, _topic: Topic, _episode: u32, _slots: &mut Slots<F>) {}
    /// The run is stopping: finish what is open (the recorder's files).
    fn finish(&mut self) -> Result<(), StepError> {
        Ok(())
    }
}

/// Why a step failed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// Its codelet failed.
    #[error(transparent)]
    Codelet(#[from] CodeletError),
    /// A received message was not what this build expects.
    #[error(transparent)]
    Message(#[from] MessageError),
    /// The episode-end hook failed (cognition's checkpoint).
    #[error("the episode-end hook failed")]
    Hook(#[source] BoxError),
    /// The recorder's sink failed.
    #[error("the recorder failed")]
    Sink(#[source] BoxError),
    /// A ring asked to run episodes holds no step of this actor.
    #[error("the ring has no {0} step")]
    Missing(&'static str),
    /// A ring was given two steps of this actor.
    #[error("the ring has two {0} steps")]
    Twice(&'static str),
}

/// Fills the partners of `step`'s trigger in `slots` that the pairing rule leaves
/// without a message (a previous-step input at an episode's first step). The others
/// are already in their slots: in direct calls, because the graph's order put them
/// there; over a transport, because the node received them by their stamp.
fn fill_unsent<F: FrameStore>(step: &dyn Step<F>, slots: &mut Slots<F>) {
    let spec = step.actor().spec();
    let trigger = *slots.header(spec.trigger);
    for p in spec.partners {
        if p.pairing == Pairing::PreviousStep && trigger.begins_episode() {
            step.initial(p.topic, trigger.episode, slots);
        }
    }
}

/// Slots for `step`'s node, its previous-step partners at their initial value: what
/// it reads until their first message comes (free-running, it can miss the begin).
pub fn slots_for<F: FrameStore>(step: &dyn Step<F>) -> Slots<F> {
    let mut slots = Slots::default();
    for p in step.actor().spec().partners {
        if p.pairing == Pairing::PreviousStep {
            step.initial(p.topic, 0, &mut slots);
        }
    }
    slots
}

/// Runs `step` on the slots by direct call: its unsent partners, then the step.
pub fn call<F: FrameStore>(
    step: &mut dyn Step<F>,
    slots: &mut Slots<F>,
) -> Result<Done, StepError> {
    fill_unsent(step, slots);
    step.step(slots)
}

/// The sim as a step: a command in, a frame and the body out.
pub struct SimStep<S>(pub S);

impl<S: SimActor + Send + Sync + 'static, F: FrameStore> Step<F> for SimStep<S> {
    fn actor(&self) -> Actor {
        Actor::Sim
    }

    fn step(&mut self, s: &mut Slots<F>) -> Result<Done, StepError> {
        self.0.process(&s.command, (&mut s.frame, &mut s.body))?;
        Ok(Done::publish(&[Topic::Frame, Topic::Body]))
    }
}

/// Attention as a step: a frame and the control in, salience out. At an episode's
/// first frame the control is [`AttentionControl::initial`] with `goal_distance`.
pub struct AttentionStep<A> {
    /// The codelet.
    pub codelet: A,
    /// The goal distance of the step-0 control.
    pub goal_distance: f32,
}

impl<A: AttentionActor + Send + Sync + 'static, F: FrameStore> Step<F> for AttentionStep<A> {
    fn actor(&self) -> Actor {
        Actor::Attention
    }

    fn step(&mut self, s: &mut Slots<F>) -> Result<Done, StepError> {
        self.codelet
            .process((&s.frame, &s.control), &mut s.salience)?;
        Ok(Done::publish(&[Topic::Salience]))
    }

    fn initial(&self, topic: Topic, episode: u32, s: &mut Slots<F>) {
        if topic == Topic::Control {
            *s.control = AttentionControl::initial(episode, self.goal_distance);
        }
    }
}

/// What cognition does at an episode's end, before the episode's last log is sent
/// (the launcher moves on when it sees that log): write the checkpoint.
pub type EpisodeEndHook<C> = Box<dyn FnMut(&C, &StepLog) -> Result<(), BoxError> + Send + Sync>;

/// Cognition as a step: salience and the body in; the command, the control and the
/// log out, or at an episode's end the log alone, after `on_end`.
pub struct CognitionStep<C> {
    /// The codelet.
    pub codelet: C,
    /// Called at an episode's end (none in direct calls: the caller sees the summary).
    pub on_end: Option<EpisodeEndHook<C>>,
}

impl<C: CognitionActor + Send + Sync + 'static, F: FrameStore> Step<F> for CognitionStep<C> {
    fn actor(&self) -> Actor {
        Actor::Cognition
    }

    fn step(&mut self, s: &mut Slots<F>) -> Result<Done, StepError> {
        self.codelet.process(
            (&s.salience, &s.body),
            (&mut s.command, &mut s.control, &mut s.log),
        )?;
        if s.log.end == 0 {
            return Ok(Done::publish(&[
                Topic::Control,
                Topic::Command,
                Topic::StepLog,
            ]));
        }
        if let Some(hook) = self.on_end.as_mut() {
            hook(&self.codelet, &s.log).map_err(StepError::Hook)?;
        }
        Ok(Done {
            publish: &[Topic::StepLog],
            settled: None,
            ended: true,
        })
    }
}

/// Where the recorder puts every step: the log, and the frame and maps stamped with
/// the same step. A sink that fails stops the recorder with its reason.
pub trait StepSink {
    /// Takes one step.
    fn step(&mut self, log: &StepLog, frame: &Frame, salience: &Salience) -> Result<(), BoxError>;
    /// The last step taken ended its episode: returns once what was kept of the
    /// episode is final (its file written and renamed).
    fn settle(&mut self) -> Result<(), BoxError>;
    /// The run is stopping: finish what is open.
    fn finish(&mut self) -> Result<(), BoxError>;
}

/// The recorder as a step: the log with the frame and maps of its step into the sink,
/// which is settled at an episode's end and finished when the run stops.
pub struct RecordStep(pub Box<dyn StepSink + Send + Sync>);

impl<F: FrameStore> Step<F> for RecordStep {
    fn actor(&self) -> Actor {
        Actor::Recorder
    }

    fn step(&mut self, s: &mut Slots<F>) -> Result<Done, StepError> {
        self.0
            .step(&s.log, &s.frame, &s.salience)
            .map_err(StepError::Sink)?;
        let mut done = Done::publish(&[]);
        if s.log.end()?.is_some() {
            self.0.settle().map_err(StepError::Sink)?;
            done.settled = Some(s.log.header.episode);
        }
        Ok(done)
    }

    fn finish(&mut self) -> Result<(), StepError> {
        self.0.finish().map_err(StepError::Sink)
    }
}

/// The ring by direct calls: its steps in the graph's order over one set of slots.
/// One episode is [`Ring::begin`], then [`Ring::cycle`] until it returns the summary
/// ([`Ring::run_episode`]). Without the sim, the world is stepped elsewhere on
/// [`Ring::sim_io`] before each cycle (a batch of worlds, a vector environment).
pub struct Ring {
    steps: Vec<Box<dyn Step>>,
    slots: Slots,
    summary: EpisodeSummary,
}

impl Ring {
    /// The ring of `steps`, put in the graph's order; one step per actor at most.
    pub fn new(mut steps: Vec<Box<dyn Step>>) -> Result<Self, StepError> {
        steps.sort_by_key(|s| s.actor() as usize);
        if let Some(w) = steps.windows(2).find(|w| w[0].actor() == w[1].actor()) {
            return Err(StepError::Twice(w[0].actor().name()));
        }
        Ok(Self {
            steps,
            slots: Slots::default(),
            summary: EpisodeSummary::new(0),
        })
    }

    /// Its actors, in the order a cycle calls them.
    pub fn actors(&self) -> impl Iterator<Item = Actor> + '_ {
        self.steps.iter().map(|s| s.actor())
    }

    /// Sets up `episode`: the sim's next command begins it with the world seed `seed`.
    pub fn begin(&mut self, episode: u32, seed: u64) {
        *self.slots.command = Command::begin(episode, seed);
        self.summary = EpisodeSummary::new(episode);
    }

    /// The sim's input (the command) and outputs (the frame and the body).
    pub fn sim_io(&mut self) -> (&Command, &mut Frame, &mut Body) {
        let s = &mut self.slots;
        (&s.command, &mut s.frame, &mut s.body)
    }

    /// The slots: the messages of the step now.
    pub fn slots(&self) -> &Slots {
        &self.slots
    }

    /// The slots, to write.
    pub fn slots_mut(&mut self) -> &mut Slots {
        &mut self.slots
    }

    /// Calls the `k`-th step of the cycle (see [`Ring::actors`]).
    pub fn call(&mut self, k: usize) -> Result<Done, StepError> {
        call(&mut *self.steps[k], &mut self.slots)
    }

    /// Calls every step, in the graph's order.
    pub fn call_all(&mut self) -> Result<(), StepError> {
        for k in 0..self.steps.len() {
            self.call(k)?;
        }
        Ok(())
    }

    /// One cycle: every step in the graph's order, then [`Ring::end_cycle`].
    pub fn cycle(
        &mut self,
        on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<Option<EpisodeSummary>, StepError> {
        self.call_all()?;
        self.end_cycle(on_step)
    }

    /// After the steps of a cycle: `on_step` with the step's log, frame and salience
    /// (the recorder's place in direct calls); the episode's summary when it ended.
    pub fn end_cycle(
        &mut self,
        mut on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<Option<EpisodeSummary>, StepError> {
        let s = &self.slots;
        on_step(&s.log, &s.frame, &s.salience);
        Ok(self.summary.add(&s.log)?.then_some(self.summary))
    }

    /// Runs one episode; `on_step` sees every step's log, frame and salience.
    pub fn run_episode(
        &mut self,
        episode: u32,
        seed: u64,
        mut on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<EpisodeSummary, StepError> {
        for needed in [Actor::Sim, Actor::Cognition] {
            if !self.actors().any(|a| a == needed) {
                return Err(StepError::Missing(needed.name()));
            }
        }
        self.begin(episode, seed);
        loop {
            if let Some(summary) = self.cycle(&mut on_step)? {
                return Ok(summary);
            }
        }
    }

    /// The step of type `T`, if the ring has one (a trained memory, a renderer).
    pub fn find<T: 'static>(&self) -> Option<&T> {
        self.steps
            .iter()
            .find_map(|s| (&**s as &dyn Any).downcast_ref::<T>())
    }

    /// The step of type `T`, mutable.
    pub fn find_mut<T: 'static>(&mut self) -> Option<&mut T> {
        self.steps
            .iter_mut()
            .find_map(|s| (&mut **s as &mut dyn Any).downcast_mut::<T>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codelet::Codelet;
    use marta_vocab::{EpisodeEnd, Region};

    /// Stamps each frame as the sim does: step 0 on a begin, the command's step + 1
    /// after it.
    struct ToySim;
    impl Codelet for ToySim {
        const NAME: &'static str = "toy-sim";
        type Input<'a> = &'a Command;
        type Output<'a> = (&'a mut Frame, &'a mut Body);
        fn process(&mut self, c: &Command, (f, b): Self::Output<'_>) -> Result<(), CodeletError> {
            let h = c.header;
            let (step, phase) = match c.kind()? {
                CommandKind::Begin => (0, Phase::Begin),
                _ => (h.step + 1, Phase::Step),
            };
            (f.width, f.height) = (1, 1);
            f.stamp_phase(h.episode, step, phase);
            b.stamp_phase(h.episode, step, phase);
            Ok(())
        }
    }

    /// Keeps the (step, goal distance) of every control it was given.
    #[derive(Default)]
    struct ToyAttention(Vec<(u32, f32)>);
    impl Codelet for ToyAttention {
        const NAME: &'static str = "toy-attention";
        type Input<'a> = (&'a Frame, &'a AttentionControl);
        type Output<'a> = &'a mut Salience;
        fn process(
            &mut self,
            (f, c): (&Frame, &AttentionControl),
            s: &mut Salience,
        ) -> Result<(), CodeletError> {
            self.0.push((f.header.step, c.goal_distance));
            *s.header_mut() = f.header;
            Ok(())
        }
    }

    /// Sends a control whose goal distance is 100 + the step, and ends at step 3.
    struct ToyCognition;
    impl Codelet for ToyCognition {
        const NAME: &'static str = "toy-cognition";
        type Input<'a> = (&'a Salience, &'a Body);
        type Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog);
        fn process(
            &mut self,
            (s, _): (&Salience, &Body),
            (c, ctl, log): Self::Output<'_>,
        ) -> Result<(), CodeletError> {
            let (e, step) = (s.header.episode, s.header.step);
            c.kind = CommandKind::Step as u32;
            c.stamp(e, step);
            ctl.goal_distance = 100.0 + step as f32;
            ctl.goal_region = Region::Centre as u32;
            ctl.stamp(e, step);
            log.action = 1;
            log.goal_region = Region::Centre as u32;
            log.end = if step == 3 {
                EpisodeEnd::MaxSteps as u32
            } else {
                0
            };
            log.stamp(e, step);
            Ok(())
        }
    }

    fn toy_ring() -> Ring {
        let attention = AttentionStep {
            codelet: ToyAttention::default(),
            goal_distance: 0.5,
        };
        let cognition = CognitionStep {
            codelet: ToyCognition,
            on_end: None,
        };
        // Out of order on purpose: the ring puts them in the graph's.
        Ring::new(vec![
            Box::new(cognition),
            Box::new(SimStep(ToySim)),
            Box::new(attention),
        ])
        .unwrap()
    }

    fn seen(ring: &mut Ring) -> &mut Vec<(u32, f32)> {
        &mut ring
            .find_mut::<AttentionStep<ToyAttention>>()
            .unwrap()
            .codelet
            .0
    }

    #[test]
    fn attention_gets_the_initial_control_first_then_the_previous_steps() {
        let mut ring = toy_ring();
        let order: Vec<Actor> = ring.actors().collect();
        assert_eq!(order, [Actor::Sim, Actor::Attention, Actor::Cognition]);
        let summary = ring.run_episode(2, 9, |_, _, _| {}).unwrap();
        assert_eq!(summary.steps, 3);
        assert_eq!(
            seen(&mut ring),
            &[(0, 0.5), (1, 100.0), (2, 101.0), (3, 102.0)]
        );
        // A second episode starts from the initial control again.
        seen(&mut ring).clear();
        ring.run_episode(3, 9, |_, _, _| {}).unwrap();
        assert_eq!(seen(&mut ring)[0], (0, 0.5));
    }

    #[test]
    fn a_ring_without_a_sim_runs_no_episode_but_cycles_on_a_world_stepped_elsewhere() {
        let mut ring = toy_ring();
        let mut mind = Ring::new(vec![
            Box::new(AttentionStep {
                codelet: ToyAttention::default(),
                goal_distance: 0.5,
            }),
            Box::new(CognitionStep {
                codelet: ToyCognition,
                on_end: None,
            }),
        ])
        .unwrap();
        assert!(matches!(
            mind.run_episode(1, 9, |_, _, _| {}),
            Err(StepError::Missing("sim"))
        ));
        mind.begin(1, 9);
        let mut sim = SimStep(ToySim);
        let summary = loop {
            call(&mut sim, mind.slots_mut()).unwrap();
            if let Some(s) = mind.cycle(|_, _, _| {}).unwrap() {
                break s;
            }
        };
        assert_eq!(summary, ring.run_episode(1, 9, |_, _, _| {}).unwrap());
    }

    #[test]
    fn a_ring_refuses_two_steps_of_one_actor() {
        let twice = Ring::new(vec![Box::new(SimStep(ToySim)), Box::new(SimStep(ToySim))]);
        assert!(matches!(twice, Err(StepError::Twice("sim"))));
    }

    #[test]
    fn cognition_publishes_the_log_alone_when_the_episode_ends() {
        let mut slots: Slots = Slots::default();
        let mut step = CognitionStep {
            codelet: ToyCognition,
            on_end: None,
        };
        slots.salience.stamp(1, 2);
        let done = call(&mut step, &mut slots).unwrap();
        assert_eq!(
            done.publish,
            &[Topic::Control, Topic::Command, Topic::StepLog]
        );
        assert!(!done.ended);
        slots.salience.stamp(1, 3);
        let done = call(&mut step, &mut slots).unwrap();
        assert_eq!((done.publish, done.ended), (&[Topic::StepLog][..], true));
    }
}
