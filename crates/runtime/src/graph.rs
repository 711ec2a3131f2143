//! The actor graph, declared once: which actors a run has, which topics each one
//! reads and writes, which input triggers its step in lockstep, how its other inputs
//! pair with that trigger, and who begins episodes. A port that the table does not
//! declare cannot be opened, and the lockstep nodes pair their inputs by it.
//!
//! ```text
//! launcher ──Command(Begin)──▶ sim ──Frame──▶ attention ──Salience──▶ cognition
//!                               │  └──Body (fell, limit)───────────────▶ │
//!                               ◀──────────────Command(Step)─────────────┤
//!                  attention ◀──AttentionControl─────────────────────────┤
//!         launcher, recorder ◀──StepLog──────────────────────────────────┘
//!                  recorder  ◀──Frame, Salience
//!                  launcher  ◀──Settled (recorder: an episode's file is final)
//! ```

/// An actor of the graph.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Actor {
    /// World and renderer.
    Sim = 0,
    /// The attentional system.
    Attention = 1,
    /// The cognitive system.
    Cognition = 2,
    /// Records what the others publish.
    Recorder = 3,
    /// Starts episodes, collects the step logs, supervises (not a codelet).
    Launcher = 4,
}

/// A topic: one message type, published and subscribed by the actors of the graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// [`Command`]: cognition's step, the launcher's begin and shutdown.
    Command,
    /// [`Frame`]: what the camera saw.
    Frame,
    /// [`Body`]: the body's state (falls, joint limits).
    Body,
    /// [`Salience`]: the attention maps and winner.
    Salience,
    /// [`AttentionControl`]: emphasis and goals.
    Control,
    /// [`StepLog`]: one step's learning record.
    StepLog,
    /// [`Hello`]: an actor's ports are up.
    Hello,
    /// [`Settled`]: what the recorder kept of an episode is final.
    Settled,
}

/// Which message of a partner input goes with a trigger stamped (episode, step).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pairing {
    /// The one stamped with the same step.
    SameStep,
    /// The one stamped with the step before (sent with the command that made this
    /// trigger); at an episode's first step there is none, and the actor starts from
    /// the message's initial value.
    PreviousStep,
}

/// An input read alongside the trigger, and how it is paired with it in lockstep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Partner {
    /// The input.
    pub topic: Topic,
    /// Which of its messages goes with the trigger.
    pub pairing: Pairing,
}

impl Partner {
    /// The (episode, step) stamp of the partner message that goes with a trigger
    /// stamped `at`; `None` when there is none to wait for (the episode's first step
    /// of a [`Pairing::PreviousStep`] input).
    pub fn stamp(&self, at: (u32, u32), begins_episode: bool) -> Option<(u32, u32)> {
        match self.pairing {
            Pairing::SameStep => Some(at),
            Pairing::PreviousStep if begins_episode => None,
            Pairing::PreviousStep => Some((at.0, at.1.saturating_sub(1))),
        }
    }
}

/// How a codelet's node takes its inputs when it runs free (in lockstep every node
/// waits for its trigger and pairs its partners by their stamps): its intake.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Intake {
    /// Steps on every tick, new input or not, and stamps by its own count; begins the
    /// first episode (the world moves on whether or not a command came).
    SelfClocked,
    /// Steps on a new trigger, with the newest message of each input (older ones are
    /// dropped and counted).
    Latest,
    /// Takes every trigger that arrived, in order, each with the partners of its stamp
    /// (one whose partners were overwritten is dropped and counted); off the critical
    /// path, so it blocks at once rather than spin.
    DrainAll,
}

/// One actor's place in the graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ActorSpec {
    /// The actor.
    pub actor: Actor,
    /// Its name on the command line, in node names and logs.
    pub name: &'static str,
    /// The input whose arrival makes it step in lockstep.
    pub trigger: Topic,
    /// The inputs it pairs with its trigger in lockstep; every other input that is not
    /// the trigger is read as it comes.
    pub partners: &'static [Partner],
    /// Every topic it reads.
    pub inputs: &'static [Topic],
    /// Every topic it writes.
    pub outputs: &'static [Topic],
    /// Whether it begins episodes in lockstep (free-running, sim begins the first and
    /// cognition each next one).
    pub begins_episodes: bool,
    /// How its node runs free; `None`: not a codelet, so it has no node (the launcher).
    pub free: Option<Intake>,
    /// Whether a run starts it only when it records something.
    pub only_recording: bool,
}

const fn same_step(topic: Topic) -> Partner {
    Partner {
        topic,
        pairing: Pairing::SameStep,
    }
}

/// The graph, a row per actor in `Actor` order. Step-0 inputs that nobody has sent
/// yet (attention's control at an episode's first frame) are
/// [`AttentionControl::initial`].
pub const GRAPH: &[ActorSpec] = &[
    ActorSpec {
        actor: Actor::Sim,
        name: "sim",
        trigger: Topic::Command,
        partners: &[],
        inputs: &[Topic::Command],
        outputs: &[Topic::Frame, Topic::Body, Topic::Hello],
        begins_episodes: false,
        free: Some(Intake::SelfClocked),
        only_recording: false,
    },
    ActorSpec {
        actor: Actor::Attention,
        name: "attention",
        trigger: Topic::Frame,
        partners: &[Partner {
            topic: Topic::Control,
            pairing: Pairing::PreviousStep,
        }],
        inputs: &[Topic::Frame, Topic::Control],
        outputs: &[Topic::Salience, Topic::Hello],
        begins_episodes: false,
        free: Some(Intake::Latest),
        only_recording: false,
    },
    ActorSpec {
        actor: Actor::Cognition,
        name: "cognition",
        trigger: Topic::Salience,
        partners: &[same_step(Topic::Body)],
        inputs: &[Topic::Salience, Topic::Body],
        outputs: &[Topic::Command, Topic::Control, Topic::StepLog, Topic::Hello],
        begins_episodes: false,
        free: Some(Intake::Latest),
        only_recording: false,
    },
    ActorSpec {
        actor: Actor::Recorder,
        name: "recorder",
        trigger: Topic::StepLog,
        partners: &[same_step(Topic::Frame), same_step(Topic::Salience)],
        inputs: &[Topic::StepLog, Topic::Frame, Topic::Salience],
        outputs: &[Topic::Settled, Topic::Hello],
        begins_episodes: false,
        free: Some(Intake::DrainAll),
        only_recording: true,
    },
    ActorSpec {
        actor: Actor::Launcher,
        name: "launcher",
        trigger: Topic::StepLog,
        partners: &[],
        inputs: &[Topic::StepLog, Topic::Settled, Topic::Hello],
        outputs: &[Topic::Command],
        begins_episodes: true,
        free: None,
        only_recording: false,
    },
];

impl Actor {
    /// The codelets a run starts, in the graph's order (the launcher is not one):
    /// without those that only record when nothing is recorded, so that no idle actor
    /// wakes on every step; `codelets(true)` is every codelet.
    pub fn codelets(recording: bool) -> Vec<Actor> {
        GRAPH
            .iter()
            .filter(|s| s.free.is_some() && (recording || !s.only_recording))
            .map(|s| s.actor)
            .collect()
    }

    /// How its node runs free (`None` for the launcher, which has no node).
    pub fn intake(self) -> Option<Intake> {
        self.spec().free
    }

    /// Its entry in [`GRAPH`].
    pub fn spec(self) -> &'static ActorSpec {
        &GRAPH[self as usize]
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// The actor with this name.
    pub fn from_name(name: &str) -> Option<Actor> {
        GRAPH.iter().find(|s| s.name == name).map(|s| s.actor)
    }

    /// The actor with this `Hello::actor` code.
    pub fn from_code(code: u32) -> Option<Actor> {
        GRAPH.get(code as usize).map(|s| s.actor)
    }

    /// Whether it reads `topic`.
    pub fn reads(self, topic: Topic) -> bool {
        self.spec().inputs.contains(&topic)
    }

    /// Whether it writes `topic`.
    pub fn writes(self, topic: Topic) -> bool {
        self.spec().outputs.contains(&topic)
    }

    /// How it pairs input `topic` with its trigger, if it is a partner input.
    pub fn partner(self, topic: Topic) -> Option<Partner> {
        self.spec()
            .partners
            .iter()
            .find(|p| p.topic == topic)
            .copied()
    }
}

impl Topic {
    /// Every actor that writes it.
    pub fn publishers(self) -> impl Iterator<Item = Actor> {
        GRAPH
            .iter()
            .filter(move |s| s.outputs.contains(&self))
            .map(|s| s.actor)
    }

    /// Every actor that reads it.
    pub fn subscribers(self) -> impl Iterator<Item = Actor> {
        GRAPH
            .iter()
            .filter(move |s| s.inputs.contains(&self))
            .map(|s| s.actor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_a_writer_and_a_reader() {
        for t in [
            Topic::Command,
            Topic::Frame,
            Topic::Body,
            Topic::Salience,
            Topic::Control,
            Topic::StepLog,
            Topic::Hello,
            Topic::Settled,
        ] {
            assert!(t.publishers().count() > 0, "{t:?} has no writer");
            assert!(t.subscribers().count() > 0, "{t:?} has no reader");
        }
    }

    #[test]
    fn the_table_is_indexed_by_actor_and_triggers_are_inputs() {
        for (i, s) in GRAPH.iter().enumerate() {
            assert_eq!(s.actor as usize, i);
            assert!(s.inputs.contains(&s.trigger));
            assert_eq!(Actor::from_name(s.name), Some(s.actor));
        }
    }

    #[test]
    fn every_message_type_names_its_topic() {
        use crate::messages::{AttentionControl, Body, Command, Frame, Hello, Message};
        use crate::messages::{Salience, StepLog};
        assert_eq!(Command::TOPIC, Topic::Command);
        assert_eq!(Frame::TOPIC, Topic::Frame);
        assert_eq!(Body::TOPIC, Topic::Body);
        assert_eq!(Salience::TOPIC, Topic::Salience);
        assert_eq!(AttentionControl::TOPIC, Topic::Control);
        assert_eq!(StepLog::TOPIC, Topic::StepLog);
        assert_eq!(Hello::TOPIC, Topic::Hello);
        assert_eq!(crate::messages::Settled::TOPIC, Topic::Settled);
    }

    #[test]
    fn partners_are_inputs_other_than_the_trigger_and_one_actor_begins_episodes() {
        for s in GRAPH {
            for p in s.partners {
                assert!(s.inputs.contains(&p.topic), "{:?} {:?}", s.actor, p.topic);
                assert_ne!(p.topic, s.trigger, "{:?}", s.actor);
            }
        }
        let self_clocked: Vec<Actor> = GRAPH
            .iter()
            .filter(|s| s.free == Some(Intake::SelfClocked))
            .map(|s| s.actor)
            .collect();
        assert_eq!(
            self_clocked,
            [Actor::Sim],
            "one actor keeps the world's time"
        );
        let beginners: Vec<Actor> = GRAPH
            .iter()
            .filter(|s| s.begins_episodes)
            .map(|s| s.actor)
            .collect();
        assert_eq!(beginners, [Actor::Launcher]);
    }

    #[test]
    fn pairing_takes_the_same_step_or_the_one_before_and_nothing_at_a_beginning() {
        let control = Actor::Attention.partner(Topic::Control).unwrap();
        assert_eq!(control.stamp((3, 7), false), Some((3, 6)));
        assert_eq!(control.stamp((3, 0), true), None);
        let body = Actor::Cognition.partner(Topic::Body).unwrap();
        assert_eq!(body.stamp((3, 7), false), Some((3, 7)));
        assert_eq!(body.stamp((3, 0), true), Some((3, 0)));
        assert_eq!(Actor::Sim.partner(Topic::Command), None);
    }

    #[test]
    fn the_codelets_are_every_actor_but_the_launcher() {
        let from_graph: Vec<Actor> = GRAPH
            .iter()
            .map(|s| s.actor)
            .filter(|a| *a != Actor::Launcher)
            .collect();
        assert_eq!(from_graph, Actor::codelets(true));
        for a in Actor::codelets(true) {
            assert!(a.writes(Topic::Hello), "{a:?} must say hello");
        }
    }

    #[test]
    fn a_run_that_records_nothing_starts_no_recorder() {
        assert_eq!(Actor::codelets(true).len(), GRAPH.len() - 1);
        assert!(!Actor::codelets(false).contains(&Actor::Recorder));
        let ring = [Actor::Sim, Actor::Attention, Actor::Cognition];
        assert_eq!(Actor::codelets(false), ring);
    }

    #[test]
    fn the_lockstep_loop_closes_sim_attention_cognition_sim() {
        // Each codelet's trigger is written by the one before it.
        let ring = [Actor::Sim, Actor::Attention, Actor::Cognition];
        for k in 0..3 {
            let (from, to) = (ring[k], ring[(k + 1) % 3]);
            assert!(from.writes(to.spec().trigger), "{from:?} → {to:?}");
        }
    }
}
