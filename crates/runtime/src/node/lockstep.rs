//! The lockstep loop: every step waits for its input, so nothing is lost.

use super::ports::Ports;
use super::{Node, NodeError};
use crate::carry::NodeSlots;
use crate::graph::Topic;
use crate::messages::CommandKind;
use crate::ring::Step;

/// Lockstep: wait for the trigger, receive its partners by their stamps, step, publish.
pub(super) fn lockstep<S: Step>(
    n: &mut Node<'_>,
    ports: &mut Ports,
    s: &mut NodeSlots,
    step: &mut S,
) -> Result<(), NodeError> {
    let (actor, spec) = (S::ACTOR, S::ACTOR.spec());
    loop {
        ports.receive(spec.trigger, n, actor, s)?;
        n.stats.ticks += 1;
        if spec.trigger == Topic::Command && s.command.kind()? == CommandKind::Shutdown {
            return Ok(());
        }
        let h = *s.header(spec.trigger);
        for p in spec.partners {
            if let Some(at) = p.stamp((h.episode, h.step), h.begins_episode()) {
                ports.receive_at(p.topic, n, actor, at, s)?;
            }
        }
        ports.lend(actor, s)?;
        let done = crate::ring::call(step, s)?;
        ports.publish(done, n, actor, s)?;
        n.stats.processed += 1;
    }
}
