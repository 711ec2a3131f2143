//! One node per actor of the [graph](crate::graph) over iceoryx2, on either clock:
//!
//! - **lockstep**: each actor waits for its trigger, pairs it with the other inputs
//!   of the same step, processes and publishes; nothing is lost, so a run is
//!   deterministic;
//! - **free-running**: each actor ticks at its own period, takes the latest message
//!   of each input (older ones are dropped and counted), and publishes.
//!
//! One runner serves every actor: it opens the ports its graph row declares, fills
//! the ring's [`Slots`] from them by the row's trigger and pairing, calls the actor's
//! [`Step`] (the same one direct calls use) and publishes what the step names.

use crate::carry::{Carry, NodeSlots};
use crate::codelet::BoxError;
use crate::graph::{Actor, Topic};
use crate::ipc::{Endpoint, Inbox, IpcError, OpenError, Outbox, ReceiveError, SendError};
use crate::messages::{
    AttentionControl, Body, Command, CommandKind, Frame, Hello, Message, MessageError, Salience,
    Settled, StepLog,
};
use crate::ring::{Done, Step, StepError, StepSink};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long an idle lockstep actor waits for its next input before it gives up.
const IDLE: Duration = Duration::from_secs(3600);
/// How long a lockstep actor waits for the partner of an input it has.
const PARTNER: Duration = Duration::from_secs(30);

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
    /// A step failed.
    #[error(transparent)]
    Step(#[from] StepError),
    /// The recorder's sink failed to finish.
    #[error("the recorder failed")]
    Sink(#[source] BoxError),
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

/// One topic's ports of a node: the inbox if its row reads it, the outbox if it
/// writes it.
struct Port<T: Carry> {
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

    fn inbox(&self, actor: Actor) -> Result<&Inbox<T>, OpenError> {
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
struct Ports {
    command: Port<Command>,
    frame: Port<Frame>,
    body: Port<Body>,
    salience: Port<Salience>,
    control: Port<AttentionControl>,
    log: Port<StepLog>,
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
    fn open(n: &mut Node<'_>, actor: Actor) -> Result<Self, NodeError> {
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

    fn receive(
        &mut self,
        t: Topic,
        n: &Node<'_>,
        a: Actor,
        s: &mut NodeSlots,
    ) -> Result<(), NodeError> {
        port!(self, t, a, |p| p.receive(n, a, s))
    }

    fn receive_at(
        &mut self,
        t: Topic,
        n: &Node<'_>,
        a: Actor,
        at: (u32, u32),
        s: &mut NodeSlots,
    ) -> Result<(), NodeError> {
        port!(self, t, a, |p| p.receive_at(n, a, at, s))
    }

    fn latest(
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
    fn lend(&self, a: Actor, s: &mut NodeSlots) -> Result<(), NodeError> {
        if a.writes(Topic::Frame) {
            Frame::lend(self.frame.outbox(a)?, s)?;
        }
        Ok(())
    }

    /// Publishes what the step named and tells the launcher what it settled.
    fn publish(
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
/// the sim in lockstep, until a shutdown command). Free-running, the sim begins
/// episode 1 and cognition each next one, with `world_seed`.
pub fn run<S: Step>(
    mut node: Node<'_>,
    step: &mut S,
    world_seed: &dyn Fn(u32) -> u64,
) -> Result<NodeStats, NodeError> {
    let started = Instant::now();
    let mut ports = match Ports::open(&mut node, S::ACTOR) {
        Ok(p) => p,
        Err(e) => return finish(Err(e), node, started),
    };
    let mut slots = crate::ring::slots_for(step);
    let r = match node.clock {
        Clock::Lockstep => lockstep(&mut node, &mut ports, &mut slots, step),
        Clock::Free(period) => free(&mut node, &mut ports, &mut slots, step, period, world_seed),
    };
    finish(r, node, started)
}

/// Lockstep: wait for the trigger, receive its partners by their stamps, step, publish.
fn lockstep<S: Step>(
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

/// Free-running: at every tick take the newest of each input, and step on a new
/// trigger. The sim steps on every tick, holding the head when no command came and
/// stamping by its own count; an episode that cognition ended is begun again by it.
fn free<S: Step>(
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
        SimClock { episode: 1, at: 0 }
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
                Some(clock) => clock.take(fresh, s, &mut n.stats)?,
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

/// Free-running, the sim's own count of the episode and step it is in.
struct SimClock {
    episode: u32,
    at: u32,
}

impl SimClock {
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

/// Runs the recorder node with `sink`. Lockstep, it is [`run`] with the recorder's
/// step: nothing is skipped (a full inbox makes the senders wait), and at each
/// episode's end the sink settles and the launcher is told, which counts the episode
/// done only then. Free-running, the recorder is the one actor that must see every
/// log rather than the newest: it drains its inputs, pairs each log with the frame
/// and maps of its stamp, and drops (and counts) a step whose frame or maps were
/// overwritten. On a stop it finishes the sink.
pub fn run_recorder(node: Node<'_>, sink: &mut dyn StepSink) -> Result<NodeStats, NodeError> {
    let r = match node.clock {
        Clock::Lockstep => run(node, &mut crate::ring::RecordStep(&mut *sink), &|_| 0),
        Clock::Free(period) => free_recorder(node, sink, period),
    };
    let finished = sink.finish().map_err(NodeError::Sink);
    let stats = r?;
    finished?;
    Ok(stats)
}

/// Free-running recorder: see [`run_recorder`].
fn free_recorder(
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
