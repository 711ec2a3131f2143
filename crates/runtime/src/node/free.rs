//! The free-running loops: every actor ticks at its own period and takes the newest
//! of its inputs; the recorder drains its inputs and pairs each log with its step.

use super::ports::{Port, Ports};
use super::{Node, NodeError, NodeStats, finish};
use crate::carry::{Carry, NodeSlots};
use crate::graph::{Actor, Topic};
use crate::messages::{Command, CommandKind, Message};
use crate::ring::{Done, Step, StepError, StepSink};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Free-running: at every tick take the newest of each input, and step on a new
/// trigger. The sim steps on every tick, holding the head when no command came and
/// stamping by its own count; an episode that cognition ended is begun again by it.
pub(super) fn free<S: Step>(
    n: &mut Node<'_>,
    ports: &mut Ports,
    s: &mut NodeSlots,
    step: &mut S,
    period: Duration,
    world_seed: &dyn Fn(u32) -> u64,
) -> Result<(), NodeError> {
    let (actor, spec) = (S::ACTOR, S::ACTOR.spec());
    let mut sim = (actor == Actor::Sim).then(|| {
        *s.command = Command::begin(1, world_seed(1));
        n.stats.episodes = 1;
        StepCounter { episode: 1, at: 0 }
    });
    let mut ended = 0u32;
    let mut first = sim.is_some();
    loop {
        if !first {
            n.tick(period)?;
            for p in spec.partners {
                ports.latest(p.topic, n, actor, s)?;
            }
            let fresh = ports.latest(spec.trigger, n, actor, s)?;
            match sim.as_mut() {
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
        if sim.is_none() {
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

/// Free-running recorder: see [`run_recorder`](super::run_recorder).
pub(super) fn free_recorder(
    mut n: Node<'_>,
    sink: &mut dyn StepSink,
    period: Duration,
) -> Result<NodeStats, NodeError> {
    let started = Instant::now();
    let mut ports = match Ports::open(&mut n, Actor::Recorder) {
        Ok(p) => p,
        Err(e) => return finish(Err(e), n, started),
    };
    let stamp = |h: &crate::messages::Header| (h.episode, h.step);
    let (mut frames, mut maps) = (VecDeque::new(), VecDeque::new());
    let r = (|| -> Result<(), NodeError> {
        loop {
            n.tick(period)?;
            keep(&mut frames, drain(&mut ports.frame)?);
            keep(&mut maps, drain(&mut ports.salience)?);
            let logs = drain(&mut ports.log)?;
            if logs.is_empty() {
                n.stats.stale += 1;
            }
            for log in logs {
                let at = stamp(&log.header);
                let f = frames.iter().find(|f| stamp(&f.header) == at);
                let s = maps.iter().find(|s| stamp(&s.header) == at);
                let (Some(f), Some(s)) = (f, s) else {
                    n.stats.dropped += 1;
                    continue;
                };
                sink.step(&log, f, s).map_err(StepError::Sink)?;
                n.stats.processed += 1;
            }
        }
    })();
    finish(r, n, started)
}

/// Free-running: every message that arrived on `port`, in order.
fn drain<T: Carry>(port: &mut Port<T>) -> Result<Vec<Box<T>>, NodeError> {
    let inbox = port.inbox(Actor::Recorder)?;
    let mut out = Vec::new();
    while let Some(m) = inbox.try_receive()? {
        m.check()?;
        out.push(Box::new(*m));
    }
    Ok(out)
}

/// Keeps the newest [`RECENT`] of `recent` after adding `new`.
fn keep<T>(recent: &mut VecDeque<Box<T>>, new: Vec<Box<T>>) {
    recent.extend(new);
    while recent.len() > RECENT {
        recent.pop_front();
    }
}

/// Free-running: frames and maps the recorder keeps to pair with the logs.
const RECENT: usize = 8;
