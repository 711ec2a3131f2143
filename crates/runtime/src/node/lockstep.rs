//! The lockstep loop: every step waits for its input, so nothing is lost.

use super::{Node, NodeError};
use crate::carry::{FrameSlot, NodeSlots};
use crate::graph::Topic;
use crate::messages::CommandKind;
use crate::ring::Step;
use crate::topics::Ports;

/// Lockstep: wait for the trigger, receive its partners by their stamps, step, publish.
pub(super) fn lockstep(
    n: &mut Node<'_>,
    ports: &mut Ports,
    s: &mut NodeSlots,
    step: &mut dyn Step<FrameSlot>,
) -> Result<(), NodeError> {
    let (actor, spec) = (step.actor(), step.actor().spec());
    loop {
        ports.get(spec.trigger, actor)?.receive(n, actor, s)?;
        n.stats.ticks += 1;
        if spec.trigger == Topic::Command && s.command.kind()? == CommandKind::Shutdown {
            return Ok(());
        }
        let h = *s.header(spec.trigger);
        for p in spec.partners {
            if let Some(at) = p.stamp((h.episode, h.step), h.begins_episode()) {
                ports.get(p.topic, actor)?.receive_at(n, actor, at, s)?;
            }
        }
        ports.lend(actor, s)?;
        let done = crate::ring::call(step, s)?;
        ports.publish(done, n, actor, s)?;
        n.stats.processed += 1;
    }
}
