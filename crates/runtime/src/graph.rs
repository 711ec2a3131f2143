//! The actor graph, declared once: which actors a run has, which topics each one
//! reads and writes, and which input triggers its step in lockstep. Every transport
//! (inproc, threads, processes) and both clocks (lockstep, free-running) are built
//! from this table; a port that the table does not declare cannot be opened.
//!
//! ```text
//! launcher ──Command(Begin)──▶ sim ──Frame──▶ attention ──Salience──▶ cognition
//!                               │  └──Body (fell, limit)───────────────▶ │
//!                               ◀──────────────Command(Step)─────────────┤
//!                  attention ◀──AttentionControl─────────────────────────┤
//!         launcher, recorder ◀──StepLog──────────────────────────────────┘
//!                  recorder  ◀──Frame, Salience
//! ```

use crate::messages::{AttentionControl, Body, Command, Frame, Message, Salience, StepLog};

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
    /// Every topic it reads.
    pub inputs: &'static [Topic],
    /// Every topic it writes.
    pub outputs: &'static [Topic],
}

/// The graph. Step-0 inputs that nobody has sent yet (attention's control at an
/// episode's first frame) are [`AttentionControl::initial`].
pub const GRAPH: [ActorSpec; 5] = [
    ActorSpec {
        actor: Actor::Sim,
        name: "sim",
        trigger: Topic::Command,
        inputs: &[Topic::Command],
        outputs: &[Topic::Frame, Topic::Body, Topic::Hello],
    },
    ActorSpec {
        actor: Actor::Attention,
        name: "attention",
        trigger: Topic::Frame,
        inputs: &[Topic::Frame, Topic::Control],
        outputs: &[Topic::Salience, Topic::Hello],
    },
    ActorSpec {
        actor: Actor::Cognition,
        name: "cognition",
        trigger: Topic::Salience,
        inputs: &[Topic::Salience, Topic::Body],
        outputs: &[Topic::Command, Topic::Control, Topic::StepLog, Topic::Hello],
    },
    ActorSpec {
        actor: Actor::Recorder,
        name: "recorder",
        trigger: Topic::StepLog,
        inputs: &[Topic::StepLog, Topic::Frame, Topic::Salience],
        outputs: &[Topic::Hello],
    },
    ActorSpec {
        actor: Actor::Launcher,
        name: "launcher",
        trigger: Topic::StepLog,
        inputs: &[Topic::StepLog, Topic::Hello],
        outputs: &[Topic::Command],
    },
];

impl Actor {
    /// The actors that are codelets, in `Hello::actor` order (the launcher is not).
    pub const CODELETS: [Actor; 4] = [
        Actor::Sim,
        Actor::Attention,
        Actor::Cognition,
        Actor::Recorder,
    ];

    /// The codelets a lockstep run starts: without the recorder when nothing is
    /// recorded, so that no idle actor wakes on every step.
    pub fn codelets(recording: bool) -> &'static [Actor] {
        if recording {
            &Self::CODELETS
        } else {
            &Self::CODELETS[..3]
        }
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
}

impl Topic {
    /// The topic of a message type.
    pub fn of<T: Message>() -> Topic {
        match T::NAME {
            n if n == Command::NAME => Topic::Command,
            n if n == Frame::NAME => Topic::Frame,
            n if n == Body::NAME => Topic::Body,
            n if n == Salience::NAME => Topic::Salience,
            n if n == AttentionControl::NAME => Topic::Control,
            n if n == StepLog::NAME => Topic::StepLog,
            _ => Topic::Hello,
        }
    }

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
        assert_eq!(Topic::of::<Salience>(), Topic::Salience);
        assert_eq!(Topic::of::<crate::messages::Hello>(), Topic::Hello);
    }

    #[test]
    fn the_codelets_are_every_actor_but_the_launcher() {
        let from_graph: Vec<Actor> = GRAPH
            .iter()
            .map(|s| s.actor)
            .filter(|a| *a != Actor::Launcher)
            .collect();
        assert_eq!(from_graph, Actor::CODELETS);
        for a in Actor::CODELETS {
            assert!(a.writes(Topic::Hello), "{a:?} must say hello");
        }
    }

    #[test]
    fn a_run_that_records_nothing_starts_no_recorder() {
        assert_eq!(Actor::codelets(true), Actor::CODELETS);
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
