//! A node's ports: one per topic of the ring (the set is declared with the topics),
//! opened as the node's graph row declares, and what the loops do with each one
//! (receive, pair, take the latest, drain, lend, publish), behind one object-safe
//! trait so that the loops name no topic.

use super::{Node, NodeError, undeclared};
use crate::carry::{Carry, NodeSlots};
use crate::graph::{Actor, Intake, Topic};
use crate::ipc::{Endpoint, Inbox, OpenError, Outbox};
use crate::messages::Message;
use crate::ring::Done;
use crate::topics::Ports;
use std::collections::VecDeque;
use std::time::Duration;

/// How long an idle lockstep actor waits for its next input before it gives up.
const IDLE: Duration = Duration::from_secs(3600);
/// How long a lockstep actor waits for the partner of an input it has.
const PARTNER: Duration = Duration::from_secs(30);

/// One topic's ports of a node: the inbox if its row reads it, the outbox if it
/// writes it, and (drain-all) the messages taken but not yet stepped on, with the
/// boxes of those already used, so that a drained frame costs no allocation.
pub(crate) struct Port<T: Carry> {
    inbox: Option<Inbox<T>>,
    outbox: Option<Outbox<T>>,
    pending: VecDeque<Box<T>>,
    spare: Vec<Box<T>>,
}

/// What a node's loops do with one topic's port, whatever its message type.
pub(crate) trait AnyPort {
    /// Lockstep: the next message into its slot.
    fn receive(&mut self, n: &Node<'_>, a: Actor, s: &mut NodeSlots) -> Result<(), NodeError>;
    /// Lockstep: the message stamped `at` into its slot, skipping older ones.
    fn receive_at(
        &mut self,
        n: &Node<'_>,
        a: Actor,
        at: (u32, u32),
        s: &mut NodeSlots,
    ) -> Result<(), NodeError>;
    /// Free, latest: the newest message into its slot, if one came; counts the skipped.
    fn latest(&mut self, a: Actor, dropped: &mut u64, s: &mut NodeSlots)
    -> Result<bool, NodeError>;
    /// Free, drain-all: keeps every message that arrived, in order.
    fn drain(&mut self, a: Actor) -> Result<(), NodeError>;
    /// Free, drain-all: the oldest kept message into its slot (the trigger's).
    fn pop_into(&mut self, s: &mut NodeSlots) -> bool;
    /// Free, drain-all: the kept message stamped `at` into its slot (a partner's).
    fn find_into(&self, at: (u32, u32), s: &mut NodeSlots) -> bool;
    /// Free, drain-all: keeps only the newest `n`.
    fn trim(&mut self, n: usize);
    /// Before a step: lends the slot the loan it is written in, if it is lent.
    fn lend(&self, s: &mut NodeSlots) -> Result<(), NodeError>;
    /// Sends its slot.
    fn publish(&self, a: Actor, s: &mut NodeSlots) -> Result<(), NodeError>;
    /// Blocks at once rather than spin for the next message.
    fn never_spin(&mut self);
}

impl<T: Carry> Port<T> {
    /// The ports `actor`'s row gives topic `T::TOPIC`.
    pub(crate) fn open(ep: &Endpoint, actor: Actor) -> Result<Self, OpenError> {
        let inbox = actor.reads(T::TOPIC).then(|| ep.inbox::<T>()).transpose()?;
        let outbox = actor
            .writes(T::TOPIC)
            .then(|| ep.outbox::<T>())
            .transpose()?;
        Ok(Self {
            inbox,
            outbox,
            pending: VecDeque::new(),
            spare: Vec::new(),
        })
    }

    fn inbox(&self, actor: Actor) -> Result<&Inbox<T>, OpenError> {
        inbox_of(&self.inbox, actor)
    }

    fn outbox(&self, actor: Actor) -> Result<&Outbox<T>, OpenError> {
        self.outbox
            .as_ref()
            .ok_or_else(|| undeclared(actor, "write", T::TOPIC))
    }
}

/// The inbox of a port whose row reads its topic.
fn inbox_of<T: Carry>(inbox: &Option<Inbox<T>>, actor: Actor) -> Result<&Inbox<T>, OpenError> {
    inbox
        .as_ref()
        .ok_or_else(|| undeclared(actor, "read", T::TOPIC))
}

/// The inbox, to take from.
fn inbox_of_mut<T: Carry>(
    inbox: &mut Option<Inbox<T>>,
    actor: Actor,
) -> Result<&mut Inbox<T>, OpenError> {
    inbox
        .as_mut()
        .ok_or_else(|| undeclared(actor, "read", T::TOPIC))
}

impl<T: Carry> AnyPort for Port<T> {
    fn receive(&mut self, n: &Node<'_>, a: Actor, s: &mut NodeSlots) -> Result<(), NodeError> {
        let m = self.inbox(a)?.receive_timeout(n.ep, IDLE, n.stop)?;
        m.check()?;
        T::put(m, s);
        Ok(())
    }

    fn receive_at(
        &mut self,
        n: &Node<'_>,
        a: Actor,
        at: (u32, u32),
        s: &mut NodeSlots,
    ) -> Result<(), NodeError> {
        let inbox = self.inbox(a)?;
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

    fn latest(
        &mut self,
        a: Actor,
        dropped: &mut u64,
        s: &mut NodeSlots,
    ) -> Result<bool, NodeError> {
        let inbox = inbox_of_mut(&mut self.inbox, a)?;
        let before = inbox.dropped();
        let m = inbox.latest()?;
        *dropped += inbox.dropped() - before;
        let Some(m) = m else { return Ok(false) };
        m.check()?;
        T::put(m, s);
        Ok(true)
    }

    fn drain(&mut self, a: Actor) -> Result<(), NodeError> {
        let inbox = inbox_of(&self.inbox, a)?;
        while let Some(m) = inbox.try_receive()? {
            m.check()?;
            let mut kept = self.spare.pop().unwrap_or_else(T::boxed);
            m.copy_into(&mut kept);
            self.pending.push_back(kept);
        }
        Ok(())
    }

    fn pop_into(&mut self, s: &mut NodeSlots) -> bool {
        let Some(m) = self.pending.pop_front() else {
            return false;
        };
        m.copy_into(T::slot(s));
        self.spare.push(m);
        true
    }

    fn find_into(&self, at: (u32, u32), s: &mut NodeSlots) -> bool {
        let stamped = |m: &T| {
            let h = Message::header(m);
            (h.episode, h.step) == at
        };
        let Some(m) = self.pending.iter().find(|m| stamped(m)) else {
            return false;
        };
        m.copy_into(T::slot(s));
        true
    }

    fn trim(&mut self, n: usize) {
        while self.pending.len() > n {
            self.spare.extend(self.pending.pop_front());
        }
    }

    fn lend(&self, s: &mut NodeSlots) -> Result<(), NodeError> {
        match &self.outbox {
            Some(out) => Ok(T::lend(out, s)?),
            None => Ok(()),
        }
    }

    fn publish(&self, a: Actor, s: &mut NodeSlots) -> Result<(), NodeError> {
        Ok(T::send(self.outbox(a)?, s)?)
    }

    fn never_spin(&mut self) {
        if let Some(inbox) = self.inbox.as_mut() {
            inbox.set_spin(crate::spin::Spin::never());
        }
    }
}

impl Ports {
    /// The ports of `actor`'s row, inputs first, then the hello.
    pub(super) fn open(n: &mut Node<'_>, actor: Actor) -> Result<Self, NodeError> {
        let mut ports = Self::open_all(n.ep, actor)?;
        if actor.intake() == Some(Intake::DrainAll) {
            // Off the critical path: block at once rather than spin for the next log.
            ports.get(actor.spec().trigger, actor)?.never_spin();
        }
        n.hello(actor)?;
        Ok(ports)
    }

    /// The port of `topic`, which `actor` steps on (the hello and the settled have
    /// none: the node sends them).
    pub(super) fn get(
        &mut self,
        topic: Topic,
        actor: Actor,
    ) -> Result<&mut dyn AnyPort, NodeError> {
        self.port(topic)
            .ok_or_else(|| undeclared(actor, "step on", topic).into())
    }

    /// Lends the step the loans of the outputs it fills in place (the sim's frame).
    pub(super) fn lend(&mut self, a: Actor, s: &mut NodeSlots) -> Result<(), NodeError> {
        for &t in a.spec().outputs {
            if let Some(p) = self.port(t) {
                p.lend(s)?;
            }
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
            self.get(t, a)?.publish(a, s)?;
        }
        if let Some(episode) = done.settled {
            n.settled(a, episode)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::carry::NodeSlots;
    use crate::messages::{Frame, StepLog};

    fn kept<T: Carry>(stamps: &[(u32, u32)]) -> Port<T> {
        let pending = stamps
            .iter()
            .map(|&(e, s)| {
                let mut m = T::boxed();
                m.stamp(e, s);
                m
            })
            .collect();
        Port {
            inbox: None,
            outbox: None,
            pending,
            spare: Vec::new(),
        }
    }

    #[test]
    fn a_drained_trigger_comes_out_oldest_first_and_finds_the_partner_of_its_stamp() {
        let mut logs = kept::<StepLog>(&[(1, 4), (1, 5)]);
        let mut frames = kept::<Frame>(&[(1, 3), (1, 4), (1, 5)]);
        let mut s = NodeSlots::default();
        assert!(logs.pop_into(&mut s));
        assert_eq!(s.log.header.step, 4);
        assert!(frames.find_into((1, 4), &mut s));
        assert_eq!(s.frame.header.step, 4);
        assert!(logs.pop_into(&mut s));
        assert!(!logs.pop_into(&mut s), "every log is taken once");
        assert!(!frames.find_into((2, 0), &mut s), "no frame of that stamp");
        frames.trim(1);
        assert!(!frames.find_into((1, 4), &mut s), "trimmed to the newest");
        assert!(frames.find_into((1, 5), &mut s));
    }
}
