//! The free-running loops, one per [`Intake`] of the graph: every actor ticks at its
//! own period; a latest-wins actor takes the newest of its inputs, the self-clocked
//! one (the sim) steps on every tick, and a drain-all actor (the recorder) takes every
//! trigger with the partners of its stamp. The recorder's step is the lockstep one, so
//! free-running too it settles each episode's files at its end.

use super::{Node, NodeError, NodeStats};
use crate::carry::{FrameSlot, NodeSlots};
use crate::graph::{Intake, Topic};
use crate::messages::{Command, CommandKind, Message};
use crate::ring::{Done, Step};
use crate::topics::Ports;
use std::time::Duration;

/// Free-running, by the actor's policy.
pub(super) fn free(
    n: &mut Node<'_>,
    ports: &mut Ports,
    s: &mut NodeSlots,
    step: &mut dyn Step<FrameSlot>,
    period: Duration,
    world_seed: &dyn Fn(u32) -> u64,
) -> Result<(), NodeError> {
    let actor = step.actor();
    match actor.intake() {
        Some(Intake::DrainAll) => drain_all(n, ports, s, step, period),
        Some(Intake::SelfClocked) => latest(n, ports, s, step, (period, true), world_seed),
        Some(Intake::Latest) => latest(n, ports, s, step, (period, false), world_seed),
        None => Err(NodeError::NotANode(actor.name())),
    }
}

/// At every tick take the newest of each input, and step on a new trigger. A
/// self-clocked actor steps on every tick, holding the head when no command came and
/// stamping by its own count, and begins episode 1; an episode that a step ended is
/// begun again by that actor, with `world_seed`.
fn latest(
    n: &mut Node<'_>,
    ports: &mut Ports,
    s: &mut NodeSlots,
    step: &mut dyn Step<FrameSlot>,
    (period, self_clocked): (Duration, bool),
    world_seed: &dyn Fn(u32) -> u64,
) -> Result<(), NodeError> {
    let (actor, spec) = (step.actor(), step.actor().spec());
    let mut clock = self_clocked.then(|| {
        *s.command = Command::begin(1, world_seed(1));
        n.stats.episodes = 1;
        StepCounter { episode: 1, at: 0 }
    });
    let mut ended = 0u32;
    let mut first = clock.is_some();
    loop {
        if !first {
            n.tick(period)?;
            for p in spec.partners {
                let dropped = &mut n.stats.dropped;
                ports.get(p.topic, actor)?.latest(actor, dropped, s)?;
            }
            let dropped = &mut n.stats.dropped;
            let fresh = ports.get(spec.trigger, actor)?.latest(actor, dropped, s)?;
            match clock.as_mut() {
                Some(count) => count.take(fresh, s, &mut n.stats)?,
                None if fresh && s.header(spec.trigger).episode != ended => {}
                None => {
                    n.stats.stale += 1;
                    continue;
                }
            }
        }
        first = false;
        ports.lend(actor, s)?;
        let done = crate::ring::call(step, s)?;
        ports.publish(done, n, actor, s)?;
        if clock.is_none() {
            n.stats.processed += 1;
        }
        if done.ended {
            // Free-running has no launcher in the loop: ask for the next episode.
            ended = s.log.header.episode;
            let next = ended + 1;
            *s.command = Command::begin(next, world_seed(next));
            ports.publish(Done::publish(&[Topic::Command]), n, actor, s)?;
            n.stats.episodes += 1;
        }
    }
}

/// At every tick, keep every message that arrived on each input; step on each
/// trigger in order, with the partners of its stamp, and drop (and count) a trigger
/// whose partners were overwritten.
fn drain_all(
    n: &mut Node<'_>,
    ports: &mut Ports,
    s: &mut NodeSlots,
    step: &mut dyn Step<FrameSlot>,
    period: Duration,
) -> Result<(), NodeError> {
    let (actor, spec) = (step.actor(), step.actor().spec());
    loop {
        n.tick(period)?;
        for &t in spec.inputs {
            ports.get(t, actor)?.drain(actor)?;
        }
        let mut any = false;
        while ports.get(spec.trigger, actor)?.pop_into(s) {
            any = true;
            let h = *s.header(spec.trigger);
            let mut paired = true;
            for p in spec.partners {
                paired &= ports.get(p.topic, actor)?.find_into((h.episode, h.step), s);
            }
            if !paired {
                n.stats.dropped += 1;
                continue;
            }
            ports.lend(actor, s)?;
            let done = crate::ring::call(step, s)?;
            ports.publish(done, n, actor, s)?;
            n.stats.processed += 1;
        }
        if !any {
            n.stats.stale += 1;
        }
        for p in spec.partners {
            ports.get(p.topic, actor)?.trim(RECENT);
        }
    }
}

/// Free-running, the sim's own count of the episode and step it is in: it stamps
/// the commands, and tells no time (the recording's clock is `marta_record::SimClock`).
struct StepCounter {
    episode: u32,
    at: u32,
}

impl StepCounter {
    /// The command of this tick: a new one as it came (a begin restarts the count),
    /// or none, which holds the head while the world moves on.
    fn take(
        &mut self,
        fresh: bool,
        s: &mut NodeSlots,
        stats: &mut NodeStats,
    ) -> Result<(), NodeError> {
        let cmd = &mut s.command;
        if fresh && cmd.kind()? == CommandKind::Begin {
            (self.episode, self.at) = (cmd.header.episode, 0);
            stats.episodes += 1;
            stats.processed += 1;
            return Ok(());
        }
        if fresh {
            stats.processed += 1;
        } else {
            cmd.kind = CommandKind::Step as u32;
            (cmd.yaw_delta, cmd.pitch_delta) = (0.0, 0.0);
            stats.stale += 1;
        }
        cmd.stamp(self.episode, self.at);
        self.at += 1;
        Ok(())
    }
}

/// Free-running: the partners' messages a drain-all actor keeps to pair with its
/// triggers.
const RECENT: usize = 8;
