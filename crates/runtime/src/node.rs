//! One node per actor of the [graph](crate::graph) over iceoryx2, on either clock:
//!
//! - **lockstep**: each actor waits for its trigger, pairs it with the other inputs
//!   of the same step, processes and publishes; nothing is lost, so a run is
//!   deterministic;
//! - **free-running**: each actor ticks at its own period and takes its inputs by its
//!   row's intake: the latest message of each (older ones are dropped and counted),
//!   or, the recorder, every one; then publishes.
//!
//! One runner serves every actor and names none: it opens the ports its graph row
//! declares, fills the ring's [`Slots`](crate::ring::Slots) from them by the row's
//! trigger and pairing (free-running, by the row's [`Intake`](crate::graph::Intake)),
//! calls the actor's [`Step`] (the same one direct calls use), publishes what the
//! step names, and finishes the step when the node stops.
//!
//! The runner's parts, one module each: the [`Node`] and what it counts are here, the
//! ports of a graph row in `ports`, the lockstep loop in `lockstep` and the
//! free-running loops, one per policy, in `free`.

mod free;
mod lockstep;
mod ports;

use crate::carry::FrameSlot;
use crate::graph::{Actor, Topic};
use crate::ipc::{Endpoint, IpcError, OpenError, Outbox, ReceiveError, SendError};
use crate::messages::{Hello, Message, MessageError, Settled};
use crate::ring::{Step, StepError};
use crate::topics::Ports;
use free::free;
use lockstep::lockstep;
pub(crate) use ports::{AnyPort, Port};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Which clock drives the nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// Every step waits for its input.
    Lockstep,
    /// Every actor ticks with this period.
    Free(Duration),
}

/// Why a node stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The transport failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// A message was not what this build expects.
    #[error(transparent)]
    Message(#[from] MessageError),
    /// A step failed, or failed to finish.
    #[error(transparent)]
    Step(#[from] StepError),
    /// The actor has no node (its row has no intake: the launcher).
    #[error("the {0} actor is not a codelet and has no node")]
    NotANode(&'static str),
}

impl From<OpenError> for NodeError {
    fn from(e: OpenError) -> Self {
        NodeError::Ipc(e.into())
    }
}

impl From<SendError> for NodeError {
    fn from(e: SendError) -> Self {
        NodeError::Ipc(e.into())
    }
}

impl From<ReceiveError> for NodeError {
    fn from(e: ReceiveError) -> Self {
        NodeError::Ipc(e.into())
    }
}

/// What one node did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeStats {
    /// Ticks (free-running) or inputs received (lockstep).
    pub ticks: u64,
    /// Ticks that had new input and published.
    pub processed: u64,
    /// Ticks without new input.
    pub stale: u64,
    /// Messages skipped because a newer one had arrived.
    pub dropped: u64,
    /// Episodes begun (sim and cognition).
    pub episodes: u64,
    /// Seconds it ran.
    pub seconds: f64,
}

impl NodeStats {
    /// One line of `key=value` pairs.
    pub fn to_line(&self) -> String {
        format!(
            "ticks={} processed={} stale={} dropped={} episodes={} seconds={:.3}\n",
            self.ticks, self.processed, self.stale, self.dropped, self.episodes, self.seconds
        )
    }

    /// Reads [`to_line`](Self::to_line)'s output back.
    pub fn parse(text: &str) -> Option<Self> {
        let mut s = Self::default();
        for kv in text.split_whitespace() {
            let (k, v) = kv.split_once('=')?;
            match k {
                "ticks" => s.ticks = v.parse().ok()?,
                "processed" => s.processed = v.parse().ok()?,
                "stale" => s.stale = v.parse().ok()?,
                "dropped" => s.dropped = v.parse().ok()?,
                "episodes" => s.episodes = v.parse().ok()?,
                "seconds" => s.seconds = v.parse().ok()?,
                _ => return None,
            }
        }
        Some(s)
    }
}

/// A running node: its endpoint, clock, stop flag and counts.
pub struct Node<'a> {
    ep: &'a Endpoint,
    clock: Clock,
    stop: Option<&'a AtomicBool>,
    next: Instant,
    /// What it did so far.
    pub stats: NodeStats,
    // Kept open: a dropped publisher takes its undelivered messages with it.
    hello: Option<Outbox<Hello>>,
    settled: Option<Outbox<Settled>>,
}

impl<'a> Node<'a> {
    /// A node on `ep` (made with [`Endpoint::for_actor`]); `stop` ends it from another
    /// thread.
    pub fn new(ep: &'a Endpoint, clock: Clock, stop: Option<&'a AtomicBool>) -> Self {
        Self {
            ep,
            clock,
            stop,
            next: Instant::now(),
            stats: NodeStats::default(),
            hello: None,
            settled: None,
        }
    }

    /// Tells the launcher that `actor`'s ports are up (after they are all created);
    /// opens the port that says an episode is settled, if the actor's row writes it.
    pub fn hello(&mut self, actor: Actor) -> Result<(), IpcError> {
        if actor.writes(Topic::Settled) {
            self.settled = Some(self.ep.outbox::<Settled>()?);
        }
        let out = self.ep.outbox::<Hello>()?;
        let mut h = Hello::boxed();
        h.actor = actor as u32;
        h.pid = std::process::id();
        h.stamp(0, 0);
        out.send_copy(&h)?;
        self.hello = Some(out);
        Ok(())
    }

    /// Tells the launcher that what `actor` kept of `episode` is final.
    pub fn settled(&mut self, actor: Actor, episode: u32) -> Result<(), NodeError> {
        let out = self
            .settled
            .as_ref()
            .ok_or_else(|| undeclared(actor, "write", Topic::Settled))?;
        let mut m = Settled::boxed();
        m.actor = actor as u32;
        m.stamp(episode, 0);
        Ok(out.send_copy(&m)?)
    }

    /// Free-running: sleeps until the next tick.
    fn tick(&mut self, period: Duration) -> Result<(), IpcError> {
        self.next += period;
        let now = Instant::now();
        if self.next > now {
            self.ep.sleep(self.next - now)?;
        } else {
            self.next = now;
        }
        self.stats.ticks += 1;
        if self.stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
            return Err(ReceiveError::Interrupted.into());
        }
        Ok(())
    }
}

/// `actor` tried to `how` (read, write, step on) a `topic` its graph row does not give it.
fn undeclared(actor: Actor, how: &'static str, topic: Topic) -> OpenError {
    OpenError::Undeclared {
        actor: actor.name(),
        how,
        topic,
    }
}

/// Ends a node's loop: an interruption (Ctrl-C, SIGTERM, the stop flag) is a clean end.
fn finish(
    r: Result<(), NodeError>,
    node: Node<'_>,
    started: Instant,
) -> Result<NodeStats, NodeError> {
    let mut stats = node.stats;
    stats.seconds = started.elapsed().as_secs_f64();
    match r {
        Ok(()) => Ok(stats),
        Err(NodeError::Ipc(e)) if e.is_interrupted() => Ok(stats),
        Err(e) => Err(e),
    }
}

/// Runs `step` as its graph row's node on the node's clock until it is stopped (or,
/// the sim in lockstep, until a shutdown command), then finishes it. Free-running,
/// the self-clocked actor begins episode 1 and the one that ends an episode begins
/// the next, with `world_seed`.
pub fn run(
    mut node: Node<'_>,
    step: &mut dyn Step<FrameSlot>,
    world_seed: &dyn Fn(u32) -> u64,
) -> Result<NodeStats, NodeError> {
    let started = Instant::now();
    let r = match Ports::open(&mut node, step.actor()) {
        Ok(mut ports) => {
            let mut slots = crate::ring::slots_for(step);
            match node.clock {
                Clock::Lockstep => lockstep(&mut node, &mut ports, &mut slots, step),
                Clock::Free(period) => {
                    free(&mut node, &mut ports, &mut slots, step, period, world_seed)
                }
            }
        }
        Err(e) => Err(e),
    };
    let finished = step.finish();
    let stats = finish(r, node, started)?;
    finished?;
    Ok(stats)
}
