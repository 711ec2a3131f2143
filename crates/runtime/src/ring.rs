//! The ring, composed once: the messages of one step ([`Slots`], one per topic), each
//! codelet as a [`Step`] over the slots of its graph row, and the pairing rule that
//! fills a step's partner inputs. Every transport runs these same steps:
//!
//! - direct calls ([`Ring`], and [`Mind`] for a sim stepped elsewhere) call them in
//!   the graph's order over one set of slots, so nothing is copied;
//! - the iceoryx2 nodes ([`crate::node`]) receive a step's trigger and partners into
//!   their own slots, call the same step and publish what it names.

use crate::codelet::{AttentionActor, BoxError, CodeletError, CognitionActor, SimActor};
use crate::graph::{Actor, Pairing, Topic};
use crate::messages::*;
use crate::summary::EpisodeSummary;

/// Where a slot's frame lives: a box of its own (direct calls), or memory a node lends
/// it for a step (over iceoryx2, so the one large message is never copied).
pub trait FrameStore: std::ops::DerefMut<Target = Frame> {
    /// An empty frame.
    fn fresh() -> Self;
}

impl FrameStore for Box<Frame> {
    fn fresh() -> Self {
        Frame::boxed()
    }
}

/// The ring's messages, one slot per topic (the hello is the launcher's, not a step's).
pub struct Slots<F = Box<Frame>> {
    /// Cognition's (or the launcher's) command to the sim.
    pub command: Box<Command>,
    /// What the camera saw.
    pub frame: F,
    /// The body after the step.
    pub body: Box<Body>,
    /// Attention's maps and winner.
    pub salience: Box<Salience>,
    /// Emphasis and goals for attention.
    pub control: Box<AttentionControl>,
    /// Cognition's record of the step.
    pub log: Box<StepLog>,
}

impl<F: FrameStore> Default for Slots<F> {
    fn default() -> Self {
        Self {
            command: Command::boxed(),
            frame: F::fresh(),
            body: Body::boxed(),
            salience: Salience::boxed(),
            control: AttentionControl::boxed(),
            log: StepLog::boxed(),
        }
    }
}

impl<F: FrameStore> Slots<F> {
    /// The header of the message in `topic`'s slot.
    pub fn header(&self, topic: Topic) -> &Header {
        match topic {
            Topic::Command => self.command.header(),
            Topic::Frame => self.frame.header(),
            Topic::Body => self.body.header(),
            Topic::Salience => self.salience.header(),
            Topic::Control => self.control.header(),
            Topic::StepLog | Topic::Hello | Topic::Settled => self.log.header(),
        }
    }
}

/// A message type that has a slot in [`Slots`].
pub trait Slot: Message {
    /// Its slot.
    fn slot<F: FrameStore>(slots: &mut Slots<F>) -> &mut Self;
    /// Copies a received message into its slot: the whole message, or (a frame) the
    /// pixels in use.
    fn copy_into(&self, slot: &mut Self) {
        *slot = *self;
    }
}

macro_rules! slot {
    ($t:ty, $field:ident) => {
        impl Slot for $t {
            fn slot<F: FrameStore>(slots: &mut Slots<F>) -> &mut Self {
                &mut slots.$field
            }
        }
    };
}
slot!(Command, command);
slot!(Body, body);
slot!(Salience, salience);
slot!(AttentionControl, control);
slot!(StepLog, log);

impl Slot for Frame {
    fn slot<F: FrameStore>(slots: &mut Slots<F>) -> &mut Self {
        &mut slots.frame
    }

    fn copy_into(&self, slot: &mut Self) {
        let n = self.pixels().min(MAX_PIXELS);
        slot.header = self.header;
        (slot.width, slot.height, slot.reserved) = (self.width, self.height, self.reserved);
        (slot.yaw, slot.pitch) = (self.yaw, self.pitch);
        (slot.camera, slot.pioneer) = (self.camera, self.pioneer);
        slot.rgb[..3 * n].copy_from_slice(&self.rgb[..3 * n]);
        slot.depth[..n].copy_from_slice(&self.depth[..n]);
        slot.ids[..n].copy_from_slice(&self.ids[..n]);
    }
}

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
/// row's trigger and partners and writing the slots of its outputs.
pub trait Step {
    /// Its row in the graph.
    const ACTOR: Actor;
    /// Processes the step whose inputs are in `slots`.
    fn step<F: FrameStore>(&mut self, slots: &mut Slots<F>) -> Result<Done, StepError>;
    /// Writes the value a previous-step partner `topic` has at the first step of
    /// `episode`, when nothing was sent yet.
    fn initial<F: FrameStore>(&self, _topic: Topic, _episode: u32, _slots: &mut Slots<F>) {}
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
}

/// Fills the partners of `actor`'s trigger in `slots` that the pairing rule leaves
/// without a message (a previous-step input at an episode's first step). The others
/// are already in their slots: in direct calls, because the graph's order put them
/// there; over a transport, because the node received them by their stamp.
pub fn fill_unsent<S: Step, F: FrameStore>(step: &S, slots: &mut Slots<F>) {
    let spec = S::ACTOR.spec();
    let trigger = *slots.header(spec.trigger);
    for p in spec.partners {
        if p.pairing == Pairing::PreviousStep && trigger.begins_episode() {
            step.initial(p.topic, trigger.episode, slots);
        }
    }
}

/// Slots for `step`'s node, its previous-step partners at their initial value: what
/// it reads until their first message comes (free-running, it can miss the begin).
pub fn slots_for<S: Step, F: FrameStore>(step: &S) -> Slots<F> {
    let mut slots = Slots::default();
    for p in S::ACTOR.spec().partners {
        if p.pairing == Pairing::PreviousStep {
            step.initial(p.topic, 0, &mut slots);
        }
    }
    slots
}

/// Runs `step` on the slots by direct call: its unsent partners, then the step.
pub fn call<S: Step, F: FrameStore>(step: &mut S, slots: &mut Slots<F>) -> Result<Done, StepError> {
    fill_unsent(step, slots);
    step.step(slots)
}

/// The sim as a step: a command in, a frame and the body out.
pub struct SimStep<S>(pub S);

impl<S: SimActor> Step for SimStep<S> {
    const ACTOR: Actor = Actor::Sim;

    fn step<F: FrameStore>(&mut self, s: &mut Slots<F>) -> Result<Done, StepError> {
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

impl<A: AttentionActor> Step for AttentionStep<A> {
    const ACTOR: Actor = Actor::Attention;

    fn step<F: FrameStore>(&mut self, s: &mut Slots<F>) -> Result<Done, StepError> {
        self.codelet
            .process((&s.frame, &s.control), &mut s.salience)?;
        Ok(Done::publish(&[Topic::Salience]))
    }

    fn initial<F: FrameStore>(&self, topic: Topic, episode: u32, s: &mut Slots<F>) {
        if topic == Topic::Control {
            *s.control = AttentionControl::initial(episode, self.goal_distance);
        }
    }
}

/// What cognition does at an episode's end, before the episode's last log is sent
/// (the launcher moves on when it sees that log): write the checkpoint.
pub type EpisodeEndHook<C> = fn(&C, &StepLog) -> Result<(), BoxError>;

/// Cognition as a step: salience and the body in; the command, the control and the
/// log out, or at an episode's end the log alone, after `on_end`.
pub struct CognitionStep<C, H = EpisodeEndHook<C>> {
    /// The codelet.
    pub codelet: C,
    /// Called at an episode's end (none in direct calls: the caller sees the summary).
    pub on_end: Option<H>,
}

impl<C, H> Step for CognitionStep<C, H>
where
    C: CognitionActor,
    H: FnMut(&C, &StepLog) -> Result<(), BoxError>,
{
    const ACTOR: Actor = Actor::Cognition;

    fn step<F: FrameStore>(&mut self, s: &mut Slots<F>) -> Result<Done, StepError> {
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
/// which is settled at an episode's end.
pub struct RecordStep<'s>(pub &'s mut dyn StepSink);

impl Step for RecordStep<'_> {
    const ACTOR: Actor = Actor::Recorder;

    fn step<F: FrameStore>(&mut self, s: &mut Slots<F>) -> Result<Done, StepError> {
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
}

/// Attention, cognition and the slots of the ring, for a sim stepped elsewhere: by a
/// [`Ring`] alone, or with other worlds in a batch. One episode is [`Mind::begin`],
/// then the sim on [`Mind::sim_io`] and [`Mind::think`] in turn until `think` returns
/// the summary.
pub struct Mind<A, C> {
    /// Attention.
    pub attention: AttentionStep<A>,
    /// Cognition.
    pub cognition: CognitionStep<C>,
    slots: Slots,
    summary: EpisodeSummary,
}

impl<A: AttentionActor, C: CognitionActor> Mind<A, C> {
    /// Wires the codelets; `goal_distance` goes into the step-0 control.
    pub fn new(attention: A, cognition: C, goal_distance: f32) -> Self {
        Self {
            attention: AttentionStep {
                codelet: attention,
                goal_distance,
            },
            cognition: CognitionStep {
                codelet: cognition,
                on_end: None,
            },
            slots: Slots::default(),
            summary: EpisodeSummary::new(0),
        }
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

    /// The slots, for a sim that is a [`Step`].
    pub fn slots(&mut self) -> &mut Slots {
        &mut self.slots
    }

    /// After the sim: attention, then cognition, then `on_step` with the step's log,
    /// frame and salience (the recorder's place); the episode's summary when it ended
    /// with this step.
    pub fn think(
        &mut self,
        on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<Option<EpisodeSummary>, StepError> {
        self.attend()?;
        self.decide(on_step)
    }

    /// Attention's part of [`Mind::think`]: the salience of the sim's frame.
    pub fn attend(&mut self) -> Result<(), StepError> {
        call(&mut self.attention, &mut self.slots).map(drop)
    }

    /// The rest of [`Mind::think`], after [`Mind::attend`]: cognition, then `on_step`.
    pub fn decide(
        &mut self,
        mut on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<Option<EpisodeSummary>, StepError> {
        call(&mut self.cognition, &mut self.slots)?;
        let s = &self.slots;
        on_step(&s.log, &s.frame, &s.salience);
        Ok(self.summary.add(&s.log)?.then_some(self.summary))
    }
}

/// The whole ring by direct calls: the sim, then [`Mind`].
pub struct Ring<S, A, C> {
    /// The simulator.
    pub sim: SimStep<S>,
    /// Attention, cognition and the slots.
    pub mind: Mind<A, C>,
}

impl<S: SimActor, A: AttentionActor, C: CognitionActor> Ring<S, A, C> {
    /// Wires the codelets; `goal_distance` goes into the step-0 control.
    pub fn new(sim: S, attention: A, cognition: C, goal_distance: f32) -> Self {
        Self {
            sim: SimStep(sim),
            mind: Mind::new(attention, cognition, goal_distance),
        }
    }

    /// Runs one episode; `on_step` sees every step's log, frame and salience.
    pub fn run_episode(
        &mut self,
        episode: u32,
        seed: u64,
        mut on_step: impl FnMut(&StepLog, &Frame, &Salience),
    ) -> Result<EpisodeSummary, StepError> {
        self.mind.begin(episode, seed);
        loop {
            call(&mut self.sim, self.mind.slots())?;
            if let Some(summary) = self.mind.think(&mut on_step)? {
                return Ok(summary);
            }
        }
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

    #[test]
    fn attention_gets_the_initial_control_first_then_the_previous_steps() {
        let mut ring = Ring::new(ToySim, ToyAttention::default(), ToyCognition, 0.5);
        let summary = ring.run_episode(2, 9, |_, _, _| {}).unwrap();
        assert_eq!(summary.steps, 3);
        let seen = &ring.mind.attention.codelet.0;
        assert_eq!(seen, &[(0, 0.5), (1, 100.0), (2, 101.0), (3, 102.0)]);
        // A second episode starts from the initial control again.
        ring.mind.attention.codelet.0.clear();
        ring.run_episode(3, 9, |_, _, _| {}).unwrap();
        assert_eq!(ring.mind.attention.codelet.0[0], (0, 0.5));
    }

    #[test]
    fn cognition_publishes_the_log_alone_when_the_episode_ends() {
        let mut slots: Slots = Slots::default();
        let mut step = CognitionStep {
            codelet: ToyCognition,
            on_end: None::<EpisodeEndHook<ToyCognition>>,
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

    #[test]
    fn a_frame_slot_copies_only_the_pixels_in_use() {
        let mut src = Frame::boxed();
        (src.width, src.height) = (2, 1);
        src.rgb[..6].copy_from_slice(&[1, 2, 3, 4, 5, 6]);
        src.rgb[6] = 9;
        src.depth[1] = 2.5;
        let mut dst = Frame::boxed();
        src.copy_into(&mut dst);
        assert_eq!(&dst.rgb[..7], &[1, 2, 3, 4, 5, 6, 0]);
        assert_eq!((dst.width, dst.height, dst.depth[1]), (2, 1, 2.5));
    }
}
