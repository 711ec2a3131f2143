//! A node's ports: one per topic of the ring, opened as its graph row declares, and
//! what the loops do with them (receive, pair, take the latest, lend, publish).

use super::{Node, NodeError, undeclared};
use crate::carry::{Carry, NodeSlots};
use crate::graph::{Actor, Topic};
use crate::ipc::{Endpoint, Inbox, OpenError, Outbox};
use crate::messages::{AttentionControl, Body, Command, Frame, Message, Salience, StepLog};
use crate::ring::Done;
use std::time::Duration;

/// How long an idle lockstep actor waits for its next input before it gives up.
const IDLE: Duration = Duration::from_secs(3600);
/// How long a lockstep actor waits for the partner of an input it has.
const PARTNER: Duration = Duration::from_secs(30);
/// One topic's ports of a node: the inbox if its row reads it, the outbox if it
/// writes it.
pub(super) struct Port<T: Carry> {
    inbox: Option<Inbox<T>>,
    outbox: Option<Outbox<T>>,
}

impl<T: Carry> Port<T> {
    fn open(ep: &Endpoint, actor: Actor) -> Result<Self, OpenError> {
        let inbox = actor.reads(T::TOPIC).then(|| ep.inbox::<T>()).transpose()?;
        let outbox = actor
            .writes(T::TOPIC)
            .then(|| ep.outbox::<T>())
            .transpose()?;
        Ok(Self { inbox, outbox })
    }

    pub(super) fn inbox(&self, actor: Actor) -> Result<&Inbox<T>, OpenError> {
        self.inbox
            .as_ref()
            .ok_or_else(|| undeclared(actor, "read", T::TOPIC))
    }

    /// Lockstep: the next message into its slot.
    fn receive(&self, n: &Node<'_>, actor: Actor, s: &mut NodeSlots) -> Result<(), NodeError> {
        let m = self.inbox(actor)?.receive_timeout(n.ep, IDLE, n.stop)?;
        m.check()?;
        T::put(m, s);
        Ok(())
    }

    /// Lockstep: the message stamped `at` into its slot, skipping older ones.
    fn receive_at(
        &self,
        n: &Node<'_>,
        actor: Actor,
        at: (u32, u32),
        s: &mut NodeSlots,
    ) -> Result<(), NodeError> {
        let inbox = self.inbox(actor)?;
        loop {
            let m = inbox.receive_timeout(n.ep, PARTNER, n.stop)?;
            m.check()?;
            let h = Message::header(&*m);
            if (h.episode, h.step) == at {
                T::put(m, s);
                return Ok(());
            }
        }
    }

    /// Free-running: the newest message into its slot, if one came; counts the skipped.
    fn latest(
        &mut self,
        actor: Actor,
        dropped: &mut u64,
        s: &mut NodeSlots,
    ) -> Result<bool, NodeError> {
        let inbox = self
            .inbox
            .as_mut()
            .ok_or_else(|| undeclared(actor, "read", T::TOPIC))?;
        let before = inbox.dropped();
        let m = inbox.latest()?;
        *dropped += inbox.dropped() - before;
        let Some(m) = m else { return Ok(false) };
        m.check()?;
        T::put(m, s);
        Ok(true)
    }

    /// Sends its slot.
    fn publish(&self, actor: Actor, s: &mut NodeSlots) -> Result<(), NodeError> {
        Ok(T::send(self.outbox(actor)?, s)?)
    }

    fn outbox(&self, actor: Actor) -> Result<&Outbox<T>, OpenError> {
        self.outbox
            .as_ref()
            .ok_or_else(|| undeclared(actor, "write", T::TOPIC))
    }
}

/// A node's ports, one per topic of the ring, opened as its graph row declares.
pub(super) struct Ports {
    pub(super) command: Port<Command>,
    pub(super) frame: Port<Frame>,
    pub(super) body: Port<Body>,
    pub(super) salience: Port<Salience>,
    pub(super) control: Port<AttentionControl>,
    pub(super) log: Port<StepLog>,
}

/// `$body` with `$p` bound to the port of `$topic` (the hello and the settled have
/// none: the node sends them).
macro_rules! port {
    ($ports:expr, $topic:expr, $actor:expr, |$p:ident| $body:expr) => {
        match $topic {
            Topic::Command => {
                let $p = &mut $ports.command;
                $body
            }
            Topic::Frame => {
                let $p = &mut $ports.frame;
                $body
            }
            Topic::Body => {
                let $p = &mut $ports.body;
                $body
            }
            Topic::Salience => {
                let $p = &mut $ports.salience;
                $body
            }
            Topic::Control => {
                let $p = &mut $ports.control;
                $body
            }
            Topic::StepLog => {
                let $p = &mut $ports.log;
                $body
            }
            t @ (Topic::Hello | Topic::Settled) => {
                Err(NodeError::from(undeclared($actor, "step on", t)))
            }
        }
    };
}

impl Ports {
    /// The ports of `actor`'s row, inputs first, then the hello.
    pub(super) fn open(n: &mut Node<'_>, actor: Actor) -> Result<Self, NodeError> {
        let ep = n.ep;
        let ports = Self {
            command: Port::open(ep, actor)?,
            frame: Port::open(ep, actor)?,
            body: Port::open(ep, actor)?,
            salience: Port::open(ep, actor)?,
            control: Port::open(ep, actor)?,
            log: Port::open(ep, actor)?,
        };
        let mut ports = ports;
        if actor == Actor::Recorder {
            // Off the critical path: block at once rather than spin for the next log.
            if let Some(logs) = ports.log.inbox.as_mut() {
                logs.set_spin(crate::spin::Spin::never());
            }
        }
        n.hello(actor)?;
        Ok(ports)
    }

    pub(super) fn receive(
        &mut self,
        t: Topic,
        n: &Node<'_>,
        a: Actor,
        s: &mut NodeSlots,
    ) -> Result<(), NodeError> {
        port!(self, t, a, |p| p.receive(n, a, s))
    }

    pub(super) fn receive_at(
        &mut self,
        t: Topic,
        n: &Node<'_>,
        a: Actor,
        at: (u32, u32),
        s: &mut NodeSlots,
    ) -> Result<(), NodeError> {
        port!(self, t, a, |p| p.receive_at(n, a, at, s))
    }

    pub(super) fn latest(
        &mut self,
        t: Topic,
        n: &mut Node<'_>,
        a: Actor,
        s: &mut NodeSlots,
    ) -> Result<bool, NodeError> {
        let dropped = &mut n.stats.dropped;
        port!(self, t, a, |p| p.latest(a, dropped, s))
    }

    /// Lends the step the loans of the outputs it fills in place (the sim's frame).
    pub(super) fn lend(&self, a: Actor, s: &mut NodeSlots) -> Result<(), NodeError> {
        if a.writes(Topic::Frame) {
            Frame::lend(self.frame.outbox(a)?, s)?;
        }
        Ok(())
    }

    /// Publishes what the step named and tells the launcher what it settled.
    pub(super) fn publish(
        &mut self,
        done: Done,
        n: &mut Node<'_>,
        a: Actor,
        s: &mut NodeSlots,
    ) -> Result<(), NodeError> {
        for &t in done.publish {
            port!(self, t, a, |p| p.publish(a, s))?;
        }
        if let Some(episode) = done.settled {
            n.settled(a, episode)?;
        }
        Ok(())
    }
}
