//! One node per actor of the [graph](crate::graph) over iceoryx2, on either clock:
//!
//! - **lockstep**: each actor waits for its trigger, pairs it with the other inputs
//!   of the same step, processes and publishes; nothing is lost, so a run is
//!   deterministic;
//! - **free-running**: each actor ticks at its own period, takes the latest message
//!   of each input (older ones are dropped and counted), and publishes.
//!
//! The ports of every node come from the graph ([`Endpoint::for_actor`] refuses an
//! undeclared one); the codelets are the domain crates' adapters.

use crate::codelet::{BoxError, CodeletError};
use crate::graph::{Actor, Topic};
use crate::ipc::{Endpoint, Inbox, IpcError, OpenError, Outbox, ReceiveError, Received, SendError};
use crate::lockstep::{AttentionActor, CognitionActor, SimActor};
use crate::messages::{
    AttentionControl, Body, Command, CommandKind, Frame, Hello, Message, MessageError, Salience,
    StepLog,
};
use iceoryx2::prelude::ZeroCopySend;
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
    /// A codelet failed.
    #[error(transparent)]
    Codelet(#[from] CodeletError),
    /// A message was not what this build expects.
    #[error(transparent)]
    Message(#[from] MessageError),
    /// The episode-end hook failed (cognition's checkpoint).
    #[error("the episode-end hook failed")]
    Hook(#[source] BoxError),
    /// The recorder's sink failed.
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
    hello: Option<Outbox<Hello>>,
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
        }
    }

    /// Tells the launcher that `actor`'s ports are up (after they are all created).
    pub fn hello(&mut self, actor: Actor) -> Result<(), IpcError> {
        let out = self.ep.outbox::<Hello>()?;
        let mut h = Hello::boxed();
        h.actor = actor as u32;
        h.pid = std::process::id();
        h.stamp(0, 0);
        out.send_copy(&h)?;
        self.hello = Some(out);
        Ok(())
    }

    /// Tells the launcher that `actor` is done with `episode`: a hello stamped with
    /// the episode (after [`Node::hello`], which stamps none).
    pub fn settled(&mut self, actor: Actor, episode: u32) -> Result<(), SendError> {
        let Some(out) = &self.hello else {
            return Ok(());
        };
        let mut h = Hello::boxed();
        h.actor = actor as u32;
        h.pid = std::process::id();
        h.stamp(episode, 0);
        out.send_copy(&h)
    }

    /// Lockstep: the next message of `inbox`.
    fn receive<T: Message + ZeroCopySend + std::fmt::Debug>(
        &mut self,
        inbox: &Inbox<T>,
        timeout: Duration,
    ) -> Result<T, NodeError> {
        let m = inbox.receive_timeout(self.ep, timeout, self.stop)?;
        m.check()?;
        self.stats.ticks += 1;
        Ok(*m)
    }

    /// Lockstep: the message of `inbox` that the graph pairs with `actor`'s trigger
    /// stamped `at`; `None` when the pairing has none (an episode's first step).
    fn partner_of<T: Message + ZeroCopySend + std::fmt::Debug>(
        &mut self,
        actor: Actor,
        inbox: &Inbox<T>,
        at: (u32, u32),
        begins_episode: bool,
    ) -> Result<Option<T>, NodeError> {
        match paired_stamp(actor, T::TOPIC, at, begins_episode)? {
            Some(stamp) => Ok(Some(self.receive_at(inbox, stamp)?)),
            None => Ok(None),
        }
    }

    /// Lockstep: the message of `inbox` stamped (episode, step), skipping older ones.
    fn receive_at<T: Message + ZeroCopySend + std::fmt::Debug>(
        &mut self,
        inbox: &Inbox<T>,
        at: (u32, u32),
    ) -> Result<T, NodeError> {
        Ok(*self.sample_at(inbox, at)?)
    }

    /// Like [`receive_at`](Self::receive_at), but the sample itself, read in place.
    fn sample_at<T: Message + ZeroCopySend + std::fmt::Debug>(
        &mut self,
        inbox: &Inbox<T>,
        at: (u32, u32),
    ) -> Result<Received<T>, NodeError> {
        loop {
            let m = inbox.receive_timeout(self.ep, PARTNER, self.stop)?;
            m.check()?;
            let h = Message::header(&*m);
            if (h.episode, h.step) == at {
                return Ok(m);
            }
        }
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

    /// Free-running: the newest message of `inbox`, counting the skipped ones.
    fn latest<T: Message + ZeroCopySend + std::fmt::Debug>(
        &mut self,
        inbox: &mut Inbox<T>,
    ) -> Result<Option<T>, NodeError> {
        let before = inbox.dropped();
        let m = inbox.latest()?;
        self.stats.dropped += inbox.dropped() - before;
        match m {
            Some(m) => {
                m.check()?;
                Ok(Some(*m))
            }
            None => Ok(None),
        }
    }
}

/// The stamp of `actor`'s partner input `topic` for a trigger stamped `at`, by the
/// graph's pairing rule.
fn paired_stamp(
    actor: Actor,
    topic: Topic,
    at: (u32, u32),
    begins_episode: bool,
) -> Result<Option<(u32, u32)>, OpenError> {
    let partner = actor.partner(topic).ok_or(OpenError::Undeclared {
        actor: actor.name(),
        how: "pair",
        topic,
    })?;
    Ok(partner.stamp(at, begins_episode))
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

/// Runs the sim node. Free-running, it begins episode 1 itself with `world_seed(1)`
/// and holds the head when no command came.
pub fn run_sim<S: SimActor>(
    mut node: Node<'_>,
    sim: &mut S,
    world_seed: &dyn Fn(u32) -> u64,
) -> Result<NodeStats, NodeError> {
    let started = Instant::now();
    let commands = node.ep.inbox::<Command>()?;
    let frames = node.ep.outbox::<Frame>()?;
    let bodies = node.ep.outbox::<Body>()?;
    node.hello(Actor::Sim)?;
    let mut body = Body::boxed();
    let mut step = |cmd: &Command, body: &mut Body| -> Result<(), NodeError> {
        frames.send_with(|f| sim.process(cmd, (f, body)))??;
        bodies.send_copy(body)?;
        Ok(())
    };
    let r = match node.clock {
        Clock::Lockstep => loop {
            let cmd = match node.receive(&commands, IDLE) {
                Ok(c) => c,
                Err(e) => break Err(e),
            };
            if cmd.kind()? == CommandKind::Shutdown {
                break Ok(());
            }
            if let Err(e) = step(&cmd, &mut body) {
                break Err(e);
            }
            node.stats.processed += 1;
        },
        Clock::Free(period) => {
            let mut commands = commands;
            (|| -> Result<(), NodeError> {
                let mut cmd = Command::begin(1, world_seed(1));
                node.stats.episodes = 1;
                let (mut episode, mut at) = (1u32, 0u32);
                loop {
                    step(&cmd, &mut body)?;
                    node.tick(period)?;
                    match node.latest(&mut commands)? {
                        Some(c) if c.kind()? == CommandKind::Begin => {
                            (episode, at) = (c.header.episode, 0);
                            cmd = c;
                            node.stats.episodes += 1;
                            node.stats.processed += 1;
                        }
                        Some(c) => {
                            cmd = c;
                            cmd.stamp(episode, at);
                            at += 1;
                            node.stats.processed += 1;
                        }
                        None => {
                            // No command this tick: hold the head, the world moves on.
                            cmd.kind = CommandKind::Step as u32;
                            (cmd.yaw_delta, cmd.pitch_delta) = (0.0, 0.0);
                            cmd.stamp(episode, at);
                            at += 1;
                            node.stats.stale += 1;
                        }
                    }
                }
            })()
        }
    };
    finish(r, node, started)
}

/// Runs the attention node; at an episode's first frame its control is
/// [`AttentionControl::initial`] with `goal_distance`.
pub fn run_attention<A: AttentionActor>(
    mut node: Node<'_>,
    attention: &mut A,
    goal_distance: f32,
) -> Result<NodeStats, NodeError> {
    let started = Instant::now();
    let mut frames = node.ep.inbox::<Frame>()?;
    let mut controls = node.ep.inbox::<AttentionControl>()?;
    let salience = node.ep.outbox::<Salience>()?;
    node.hello(Actor::Attention)?;
    let r = (|| -> Result<(), NodeError> {
        let mut control = Box::new(AttentionControl::initial(0, goal_distance));
        let mut frame = Frame::boxed();
        loop {
            match node.clock {
                Clock::Lockstep => {
                    let f = frames.receive_timeout(node.ep, IDLE, node.stop)?;
                    f.check()?;
                    let at = (f.header.episode, f.header.step);
                    let begins = f.header.begins_episode();
                    *control = match node.partner_of(Actor::Attention, &controls, at, begins)? {
                        Some(c) => c,
                        None => AttentionControl::initial(at.0, goal_distance),
                    };
                    salience.send_with(|s| attention.process((&f, &control), s))??;
                }
                Clock::Free(period) => {
                    node.tick(period)?;
                    if let Some(c) = node.latest(&mut controls)? {
                        *control = c;
                    }
                    let before = frames.dropped();
                    let Some(f) = frames.latest()? else {
                        node.stats.stale += 1;
                        continue;
                    };
                    node.stats.dropped += frames.dropped() - before;
                    *frame = *f;
                    drop(f);
                    salience.send_with(|s| attention.process((&frame, &control), s))??;
                }
            }
            node.stats.processed += 1;
        }
    })();
    finish(r, node, started)
}

/// What cognition's node does at an episode's end, before the episode's last log is
/// sent (the launcher moves on when it sees that log): write the checkpoint.
pub type EpisodeEndHook<'a, C> = &'a mut dyn FnMut(&C, &StepLog) -> Result<(), BoxError>;

/// Runs the cognition node. Free-running, it begins the next episode itself (with
/// `world_seed`) when one ends.
pub fn run_cognition<C: CognitionActor>(
    mut node: Node<'_>,
    cognition: &mut C,
    on_end: EpisodeEndHook<'_, C>,
    world_seed: &dyn Fn(u32) -> u64,
) -> Result<NodeStats, NodeError> {
    let started = Instant::now();
    let mut inbox = node.ep.inbox::<Salience>()?;
    let mut bodies = node.ep.inbox::<Body>()?;
    let commands = node.ep.outbox::<Command>()?;
    let controls = node.ep.outbox::<AttentionControl>()?;
    let logs = node.ep.outbox::<StepLog>()?;
    node.hello(Actor::Cognition)?;
    let r = (|| -> Result<(), NodeError> {
        let (mut command, mut control, mut log) = (
            Command::boxed(),
            AttentionControl::boxed(),
            StepLog::boxed(),
        );
        let (mut salience, mut body) = (Salience::boxed(), Body::boxed());
        let mut ended_episode = 0u32;
        loop {
            match node.clock {
                Clock::Lockstep => {
                    *salience = node.receive(&inbox, IDLE)?;
                    let at = (salience.header.episode, salience.header.step);
                    let begins = salience.header.begins_episode();
                    if let Some(b) = node.partner_of(Actor::Cognition, &bodies, at, begins)? {
                        *body = b;
                    }
                }
                Clock::Free(period) => {
                    node.tick(period)?;
                    if let Some(b) = node.latest(&mut bodies)? {
                        *body = b;
                    }
                    match node.latest(&mut inbox)? {
                        Some(s) if s.header.episode != ended_episode => *salience = s,
                        _ => {
                            node.stats.stale += 1;
                            continue;
                        }
                    }
                }
            }
            cognition.process((&salience, &body), (&mut command, &mut control, &mut log))?;
            node.stats.processed += 1;
            if log.end == 0 {
                controls.send_copy(&control)?;
                commands.send_copy(&command)?;
            } else {
                on_end(cognition, &log).map_err(NodeError::Hook)?;
            }
            logs.send_copy(&log)?;
            if log.end != 0 && matches!(node.clock, Clock::Free(_)) {
                // Free-running has no launcher in the loop: ask for the next episode.
                ended_episode = log.header.episode;
                let next = ended_episode + 1;
                commands.send_copy(&Command::begin(next, world_seed(next)))?;
                node.stats.episodes += 1;
            }
        }
    })();
    finish(r, node, started)
}

/// Free-running: every message that arrived on `inbox`, in order.
fn drain<T: Message + ZeroCopySend + std::fmt::Debug>(
    inbox: &mut Inbox<T>,
) -> Result<Vec<Box<T>>, NodeError> {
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

/// Where the recorder node puts every step: the log, and the frame and maps stamped
/// with the same step. A sink that fails stops the recorder with its reason.
pub trait StepSink {
    /// Takes one step.
    fn step(&mut self, log: &StepLog, frame: &Frame, salience: &Salience) -> Result<(), BoxError>;
    /// The last step taken ended its episode: returns once what was kept of the
    /// episode is final (its file written and renamed).
    fn settle(&mut self) -> Result<(), BoxError>;
    /// The node is stopping: finish what is open.
    fn finish(&mut self) -> Result<(), BoxError>;
}

/// Runs the recorder node: it wakes on every step log and hands the sink the frame and
/// maps of the same step. Lockstep, nothing is skipped (a full inbox makes the
/// senders wait), and at each episode's end it settles the sink and says so to the
/// launcher, which counts the episode done only then; free-running, a step whose
/// frame or maps were overwritten is dropped and counted. On a stop it drains what
/// has arrived, then finishes the sink.
pub fn run_recorder(mut node: Node<'_>, sink: &mut dyn StepSink) -> Result<NodeStats, NodeError> {
    let started = Instant::now();
    let mut frames = node.ep.inbox::<Frame>()?;
    let mut salience = node.ep.inbox::<Salience>()?;
    let mut logs = node.ep.inbox::<StepLog>()?;
    logs.set_spin(crate::spin::Spin::never());
    node.hello(Actor::Recorder)?;
    let failed = NodeError::Sink;
    let stamp = |h: &crate::messages::Header| (h.episode, h.step);
    let (mut recent_frames, mut recent_salience) = (VecDeque::new(), VecDeque::new());
    let r = (|| -> Result<(), NodeError> {
        loop {
            match node.clock {
                Clock::Lockstep => {
                    let log = node.receive(&logs, IDLE)?;
                    let at = (log.header.episode, log.header.step);
                    let begins = log.header.begins_episode();
                    let (Some(fa), Some(sa)) = (
                        paired_stamp(Actor::Recorder, Topic::Frame, at, begins)?,
                        paired_stamp(Actor::Recorder, Topic::Salience, at, begins)?,
                    ) else {
                        continue;
                    };
                    // Read in place: a step that is not recorded costs no copy.
                    let f = node.sample_at(&frames, fa)?;
                    let s = node.sample_at(&salience, sa)?;
                    sink.step(&log, &f, &s).map_err(failed)?;
                    node.stats.processed += 1;
                    if log.end()?.is_some() {
                        sink.settle().map_err(failed)?;
                        node.settled(Actor::Recorder, log.header.episode)?;
                    }
                }
                Clock::Free(period) => {
                    node.tick(period)?;
                    // Free-running actors stamp by their own steps: keep the newest
                    // frames and maps, and pair each log with the ones of its step.
                    keep(&mut recent_frames, drain(&mut frames)?);
                    keep(&mut recent_salience, drain(&mut salience)?);
                    let mut any = false;
                    for log in drain(&mut logs)? {
                        any = true;
                        let at = (log.header.episode, log.header.step);
                        let f = recent_frames.iter().find(|f| stamp(&f.header) == at);
                        let s = recent_salience.iter().find(|s| stamp(&s.header) == at);
                        match (f, s) {
                            (Some(f), Some(s)) => {
                                sink.step(&log, f, s).map_err(failed)?;
                                node.stats.processed += 1;
                            }
                            _ => node.stats.dropped += 1,
                        }
                    }
                    if !any {
                        node.stats.stale += 1;
                    }
                }
            }
        }
    })();
    let finished = sink.finish().map_err(failed);
    let stats = finish(r, node, started)?;
    finished?;
    Ok(stats)
}
