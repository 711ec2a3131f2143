//! The iceoryx2 transport (feature `ipc`): one node per actor, one publish-subscribe
//! service per message type, named after the run (`marta/<run>/<Message>`), so runs
//! and tests never collide. Only this module knows about iceoryx2.

use crate::graph::Actor;
use crate::messages::Message;
use crate::spin::Spin;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut::SampleMut;
use std::time::{Duration, Instant};

/// iceoryx2's own error, kept as the cause.
pub type Cause = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a node, a service or a port could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The node could not be created.
    #[error("cannot create the iceoryx2 node `{name}`")]
    Node {
        /// Node name.
        name: String,
        /// What iceoryx2 said.
        source: Cause,
    },
    /// A service could not be opened or created.
    #[error("cannot open the service `{service}`")]
    Service {
        /// Service name.
        service: String,
        /// What iceoryx2 said.
        source: Cause,
    },
    /// A port could not be created.
    #[error("cannot create a {port} on `{service}`")]
    Port {
        /// `publisher`, `subscriber`, `notifier` or `listener`.
        port: &'static str,
        /// Service name.
        service: String,
        /// What iceoryx2 said.
        source: Cause,
    },
    /// An actor opened a port that the graph does not declare.
    #[error("the {actor} actor does not {how} {topic:?} in the actor graph")]
    Undeclared {
        /// The actor's name.
        actor: &'static str,
        /// `read`, `write` or `pair`.
        how: &'static str,
        /// The topic.
        topic: crate::graph::Topic,
    },
    /// The process was asked to stop while the ports were made.
    #[error("interrupted")]
    Interrupted,
}

/// Why a message could not be sent.
#[derive(Debug, thiserror::Error)]
#[error("cannot send on `{service}`")]
pub struct SendError {
    /// Service name.
    pub service: String,
    /// What iceoryx2 said.
    pub source: Cause,
}

/// Why no message was received.
#[derive(Debug, thiserror::Error)]
pub enum ReceiveError {
    /// Receiving failed.
    #[error("cannot receive on `{service}`")]
    Failed {
        /// Service name.
        service: String,
        /// What iceoryx2 said.
        source: Cause,
    },
    /// Nothing arrived in time.
    #[error("nothing arrived on `{service}` within {timeout:?}")]
    Timeout {
        /// Service name.
        service: String,
        /// How long it waited.
        timeout: Duration,
    },
    /// The process was asked to stop (Ctrl-C or SIGTERM, or the stop flag).
    #[error("interrupted")]
    Interrupted,
}

/// Any transport failure, by operation.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// Opening a node, service or port.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// Sending.
    #[error(transparent)]
    Send(#[from] SendError),
    /// Receiving or waiting.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
}

impl IpcError {
    /// Whether it is a stop (Ctrl-C, SIGTERM, the stop flag), which ends a node cleanly.
    pub fn is_interrupted(&self) -> bool {
        matches!(
            self,
            IpcError::Open(OpenError::Interrupted) | IpcError::Receive(ReceiveError::Interrupted)
        )
    }
}

/// Whether `e` is a transport's stop (of any operation).
pub fn is_interrupted(e: &(dyn std::error::Error + 'static)) -> bool {
    e.downcast_ref::<IpcError>()
        .is_some_and(IpcError::is_interrupted)
        || matches!(e.downcast_ref::<OpenError>(), Some(OpenError::Interrupted))
        || matches!(
            e.downcast_ref::<ReceiveError>(),
            Some(ReceiveError::Interrupted)
        )
}

/// iceoryx2's error as a cause.
fn cause(e: impl std::error::Error + Send + Sync + 'static) -> Cause {
    Box::new(e)
}

/// The service name of message `T` in run `run`.
pub fn service_name<T: Message>(run: &str) -> String {
    format!("marta/{run}/{}", T::NAME.trim_start_matches("marta::"))
}

/// Removes what dead nodes (a `kill -9`) left in `/dev/shm` and `/tmp/iceoryx2`.
/// Returns how many dead nodes were cleaned.
pub fn clean_dead_nodes() -> usize {
    set_log_level_from_env_or(LogLevel::Error);
    let config = Config::global_config();
    let mut dead = Vec::new();
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(node) = state {
            dead.push(node);
        }
        CallbackProgression::Continue
    });
    use iceoryx2::node::NodeView as _;
    dead.into_iter()
        .filter(|node| {
            let id = *node.id();
            match node.clone().try_remove_stale_resources() {
                Ok(()) => true,
                Err(iceoryx2::node::NodeCleanupFailure::InternalError) => {
                    remove_stale_tags(config, id) && retry_cleanup(config, id)
                }
                Err(_) => false,
            }
        })
        .count()
}

/// iceoryx2 (0.10) keeps a dead node's tag of a service or port that was gone
/// before the clean-up, and then cannot remove the node's folder, so the node stays
/// for ever. After a clean-up that got that far, the folder holds only such tags:
/// they name nothing, and are removed. Returns whether there were only tags.
fn remove_stale_tags(config: &Config, id: iceoryx2::identifiers::UniqueNodeId) -> bool {
    let dir = std::path::Path::new(&config.global.root_path().to_string())
        .join(config.global.node.directory.to_string())
        .join(id.value().to_string());
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return false;
    };
    let files: Vec<_> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    let is_tag = |p: &std::path::PathBuf| {
        p.extension()
            .is_some_and(|x| x == "service_tag" || x == "port_tag")
    };
    if files.is_empty() || !files.iter().all(is_tag) {
        return false;
    }
    files.iter().all(|f| std::fs::remove_file(f).is_ok())
}

/// The clean-up of node `id` again, if it is still dead.
fn retry_cleanup(config: &Config, id: iceoryx2::identifiers::UniqueNodeId) -> bool {
    match Node::<ipc::Service>::state_of(config, id) {
        Ok(Some(NodeState::Dead(node))) => node.try_remove_stale_resources().is_ok(),
        _ => false,
    }
}

/// Maps a port-creation failure to [`OpenError::Port`].
fn port_error<E: std::error::Error + Send + Sync + 'static>(
    port: &'static str,
    service: &str,
) -> impl FnOnce(E) -> OpenError {
    let service = service.to_string();
    move |e| OpenError::Port {
        port,
        service,
        source: cause(e),
    }
}

/// Blocks SIGINT and SIGTERM on this thread; returns the mask to restore.
fn hold_termination_signals() -> Option<nix::sys::signal::SigSet> {
    use nix::sys::signal::{SigSet, SigmaskHow, Signal, pthread_sigmask};
    let mut hold = SigSet::empty();
    hold.add(Signal::SIGINT);
    hold.add(Signal::SIGTERM);
    let mut old = SigSet::empty();
    pthread_sigmask(SigmaskHow::SIG_BLOCK, Some(&hold), Some(&mut old))
        .ok()
        .map(|()| old)
}

/// Restores the mask [`hold_termination_signals`] saved; a signal that came meanwhile
/// is delivered now, to the handler the node installed.
fn release_signals(old: Option<nix::sys::signal::SigSet>) {
    if let Some(old) = old {
        let _ = nix::sys::signal::pthread_sigmask(
            nix::sys::signal::SigmaskHow::SIG_SETMASK,
            Some(&old),
            None,
        );
    }
}

/// One actor's iceoryx2 node.
pub struct Endpoint {
    node: Node<ipc::Service>,
    run: String,
    delivery: Delivery,
    actor: Option<Actor>,
}

/// How the services of a run deliver. Every endpoint of a run must use the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Lockstep: nothing is ever dropped; a full receiver makes the sender wait.
    Lossless,
    /// Free-running: a full receiver loses its oldest message; the latest wins.
    LatestWins,
}

/// Longest a lockstep receiver yields before it blocks on the event; how long it
/// actually does is learned from its waits ([`Spin`]). A whole 64² step's wait fits:
/// on a 2-core virtual machine a blocked wake-up costs tens of µs per hop, and
/// spinning through the wait took processes from 86% to 109% of inproc.
pub const SPIN_CAP: Duration = Duration::from_millis(2);
/// Environment variable that sets the spin cap in µs (0: always block at once, for
/// many runs sharing few cores).
pub const SPIN_CAP_ENV: &str = "MARTA_SPIN_CAP_US";

/// Receive buffer of every subscriber.
const BUFFER: usize = 16;
/// Samples a subscriber may hold at once: the frame lent to its step, the newest
/// received and the one after it (free-running takes the latest).
const BORROWED: usize = 4;

impl Endpoint {
    /// Creates the node `name` of run `run`.
    pub fn new(run: &str, name: &str, delivery: Delivery) -> Result<Self, OpenError> {
        // iceoryx2's own log: errors only, unless IOX2_LOG_LEVEL says otherwise.
        set_log_level_from_env_or(LogLevel::Error);
        let node_err = |source: Cause| OpenError::Node {
            name: name.to_string(),
            source,
        };
        let node_name =
            NodeName::new(&format!("marta-{run}-{name}")).map_err(|e| node_err(cause(e)))?;
        // A Ctrl-C or SIGTERM while the node's files are being made would leave them
        // half made, in a state no later run can clean: hold those signals until the
        // node (and iceoryx2's handler for them) exists.
        let held = hold_termination_signals();
        let node = NodeBuilder::new()
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>();
        release_signals(held);
        let node = node.map_err(|e| node_err(cause(e)))?;
        Ok(Self {
            node,
            run: run.to_string(),
            delivery,
            actor: None,
        })
    }

    /// The node of graph actor `actor` in run `run`: it can open only the ports the
    /// graph declares for it.
    pub fn for_actor(run: &str, actor: Actor, delivery: Delivery) -> Result<Self, OpenError> {
        let mut ep = Self::new(run, actor.name(), delivery)?;
        ep.actor = Some(actor);
        Ok(ep)
    }

    /// Checks a port against the graph.
    fn declared<T: Message>(&self, write: bool) -> Result<(), OpenError> {
        let topic = T::TOPIC;
        match self.actor {
            Some(a) if write && !a.writes(topic) => Err(OpenError::Undeclared {
                actor: a.name(),
                how: "write",
                topic,
            }),
            Some(a) if !write && !a.reads(topic) => Err(OpenError::Undeclared {
                actor: a.name(),
                how: "read",
                topic,
            }),
            _ => Ok(()),
        }
    }

    /// The run id.
    pub fn run(&self) -> &str {
        &self.run
    }

    fn service<T: Message + ZeroCopySend + std::fmt::Debug>(
        &self,
    ) -> Result<
        (
            String,
            iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        ),
        OpenError,
    > {
        let name = service_name::<T>(&self.run);
        let err = |e| OpenError::Service {
            service: name.clone(),
            source: cause(e),
        };
        let sn = ServiceName::new(&name).map_err(err)?;
        let factory = self
            .node
            .service_builder(&sn)
            .publish_subscribe::<T>()
            .max_publishers(4)
            .max_subscribers(4)
            .max_nodes(8)
            .history_size(0)
            .subscriber_max_buffer_size(BUFFER)
            .subscriber_max_borrowed_samples(BORROWED)
            .enable_safe_overflow(self.delivery == Delivery::LatestWins)
            .open_or_create()
            .map_err(|e| OpenError::Service {
                service: name.clone(),
                source: cause(e),
            })?;
        Ok((name, factory))
    }

    /// The event service that wakes the receivers of `T`.
    fn event<T: Message>(
        &self,
    ) -> Result<
        (
            String,
            iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
        ),
        OpenError,
    > {
        let name = format!("{}/event", service_name::<T>(&self.run));
        let err = |e: Cause| OpenError::Service {
            service: name.clone(),
            source: e,
        };
        let sn = ServiceName::new(&name).map_err(|e| err(cause(e)))?;
        let factory = self
            .node
            .service_builder(&sn)
            .event()
            .max_notifiers(4)
            .max_listeners(4)
            .max_nodes(8)
            .open_or_create()
            .map_err(|e| err(cause(e)))?;
        Ok((name, factory))
    }

    /// Whether Ctrl-C or SIGTERM asked this process to stop.
    fn interrupted(&self) -> bool {
        self.node.wait(Duration::ZERO).is_err()
    }

    /// The data and event services of `T`, after checking the port against the graph.
    #[allow(clippy::type_complexity)]
    fn ports<T: Message + ZeroCopySend + std::fmt::Debug>(
        &self,
        write: bool,
    ) -> Result<
        (
            (
                String,
                iceoryx2::service::port_factory::publish_subscribe::PortFactory<
                    ipc::Service,
                    T,
                    (),
                >,
            ),
            (
                String,
                iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
            ),
        ),
        OpenError,
    > {
        self.declared::<T>(write)?;
        // A stop that came while the ports are made ends the start here, so that the
        // launcher's SIGKILL after its grace never lands inside a service's creation
        // (which leaves a service no clean-up finds).
        if self.interrupted() {
            return Err(OpenError::Interrupted);
        }
        Ok((self.service::<T>()?, self.event::<T>()?))
    }

    /// A publisher of `T`.
    pub fn outbox<T: Message + ZeroCopySend + std::fmt::Debug>(
        &self,
    ) -> Result<Outbox<T>, OpenError> {
        let ((service, f), (event, ef)) = self.ports::<T>(true)?;
        let strategy = match self.delivery {
            Delivery::Lossless => {
                iceoryx2::port::backpressure_strategy::BackpressureStrategy::RetryUntilDelivered
            }
            Delivery::LatestWins => {
                iceoryx2::port::backpressure_strategy::BackpressureStrategy::DiscardData
            }
        };
        let publisher = f
            .publisher_builder()
            .backpressure_strategy(strategy)
            .create()
            .map_err(port_error("publisher", &service))?;
        let notifier = ef
            .notifier_builder()
            .create()
            .map_err(port_error("notifier", &event))?;
        Ok(Outbox {
            publisher,
            notifier,
            service,
        })
    }

    /// A subscriber of `T`.
    pub fn inbox<T: Message + ZeroCopySend + std::fmt::Debug>(
        &self,
    ) -> Result<Inbox<T>, OpenError> {
        let ((service, f), (event, ef)) = self.ports::<T>(false)?;
        let subscriber = f
            .subscriber_builder()
            .buffer_size(BUFFER)
            .create()
            .map_err(port_error("subscriber", &service))?;
        let listener = ef
            .listener_builder()
            .create()
            .map_err(port_error("listener", &event))?;
        Ok(Inbox {
            subscriber,
            listener,
            service,
            dropped: 0,
            spin: std::cell::Cell::new(Spin::new(spin_cap())),
        })
    }

    /// Sleeps for `d`, returning `Interrupted` on Ctrl-C or SIGTERM.
    pub fn sleep(&self, d: Duration) -> Result<(), ReceiveError> {
        self.node.wait(d).map_err(|_| ReceiveError::Interrupted)
    }
}

/// A message that can cross the transport (for code generic over inboxes).
pub trait Payload: Message + ZeroCopySend + std::fmt::Debug {}
impl<T: Message + ZeroCopySend + std::fmt::Debug> Payload for T {}

/// A publisher that fills its messages in place in shared memory.
pub struct Outbox<T: Message + ZeroCopySend + std::fmt::Debug> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    service: String,
}

impl<T: Message + ZeroCopySend + std::fmt::Debug> Outbox<T> {
    /// Loans a sample, lets `fill` write it in place, and sends it.
    pub fn send_with<E>(
        &self,
        fill: impl FnOnce(&mut T) -> Result<(), E>,
    ) -> Result<Result<(), E>, SendError> {
        let mut sample = self.loan()?;
        if let Err(e) = fill(sample.payload_mut()) {
            return Ok(Err(e));
        }
        self.send(sample)?;
        Ok(Ok(()))
    }

    /// Loans a sample to fill in place and [`send`](Self::send) later.
    pub fn loan(&self) -> Result<Loan<T>, SendError> {
        let sample = self.publisher.loan_uninit().map_err(|e| SendError {
            service: self.service.clone(),
            source: cause(e),
        })?;
        // SAFETY: `T: Pod`, so every bit pattern is a valid `T`, and the loaned chunk is
        // mapped shared memory (bytes the OS zeroed at mapping or earlier samples wrote),
        // so viewing it as a `T` reads no uninitialised memory. Whoever fills it writes
        // the fields that receivers read, the header included.
        #[allow(unsafe_code)]
        let sample = unsafe { sample.assume_init() };
        Ok(sample)
    }

    /// Sends a loaned sample and wakes the receivers.
    pub fn send(&self, sample: Loan<T>) -> Result<(), SendError> {
        sample.send().map_err(|e| SendError {
            service: self.service.clone(),
            source: cause(e),
        })?;
        self.wake()
    }

    /// Wakes the receivers.
    fn wake(&self) -> Result<(), SendError> {
        self.notifier.notify().map(|_| ()).map_err(|e| SendError {
            service: format!("{}/event", self.service),
            source: cause(e),
        })
    }

    /// Sends a copy of a (small) message.
    pub fn send_copy(&self, value: &T) -> Result<(), SendError> {
        self.publisher.send_copy(*value).map_err(|e| SendError {
            service: self.service.clone(),
            source: cause(e),
        })?;
        self.wake()
    }
}

/// A subscriber whose messages are checked for version and size on receipt.
pub struct Inbox<T: Message + ZeroCopySend + std::fmt::Debug> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
    service: String,
    dropped: u64,
    spin: std::cell::Cell<Spin>,
}

/// A received message, still in shared memory.
pub type Received<T> = Sample<ipc::Service, T, ()>;

/// A loaned message, filled in shared memory before it is sent.
pub type Loan<T> = SampleMut<ipc::Service, T, ()>;

impl<T: Message + ZeroCopySend + std::fmt::Debug> Inbox<T> {
    /// The next message, if one is there.
    pub fn try_receive(&self) -> Result<Option<Received<T>>, ReceiveError> {
        self.subscriber.receive().map_err(|e| ReceiveError::Failed {
            service: self.service.clone(),
            source: cause(e),
        })
    }

    /// The newest message, dropping older ones (free-running: the latest wins).
    pub fn latest(&mut self) -> Result<Option<Received<T>>, ReceiveError> {
        let mut newest = None;
        while let Some(s) = self.try_receive()? {
            if newest.is_some() {
                self.dropped += 1;
            }
            newest = Some(s);
        }
        Ok(newest)
    }

    /// Sets how `receive_timeout` spins before it blocks ([`Spin::never`] for
    /// receivers off the critical path such as the launcher and the recorder).
    pub fn set_spin(&mut self, spin: Spin) {
        self.spin.set(spin);
    }

    /// Messages `latest` skipped.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Waits for the next message, up to `timeout`: blocks on the service's event (the
    /// sender notifies after every message) in slices of at most 20 ms, and re-checks
    /// `receive` after every wake-up and every slice (a wake-up can be lost, a re-check
    /// cannot).
    /// `stop`, when set, ends the wait with `Interrupted` (threads have no signals).
    pub fn receive_timeout(
        &self,
        endpoint: &Endpoint,
        timeout: Duration,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<Received<T>, ReceiveError> {
        let start = Instant::now();
        // A reply that comes within the learned budget is caught by yielding; a longer
        // wait blocks on the event and costs no CPU.
        let mut spin = self.spin.get();
        let budget = spin.budget();
        let mut got = |s: Received<T>| -> Result<Received<T>, ReceiveError> {
            spin.observe(start.elapsed());
            self.spin.set(spin);
            Ok(s)
        };
        while start.elapsed() < budget {
            if let Some(s) = self.try_receive()? {
                return got(s);
            }
            std::thread::yield_now();
        }
        loop {
            if let Some(s) = self.try_receive()? {
                return got(s);
            }
            if stop.is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
                || endpoint.interrupted()
            {
                return Err(ReceiveError::Interrupted);
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Err(ReceiveError::Timeout {
                    service: self.service.clone(),
                    timeout,
                });
            }
            let slice = (timeout - elapsed).min(Duration::from_millis(20));
            match self.listener.timed_wait(|_| {}, slice) {
                Ok(_) => {}
                // A signal ends the wait; the loop's check turns SIGINT/SIGTERM into `Interrupted`.
                Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => {}
                Err(e) => {
                    return Err(ReceiveError::Failed {
                        service: format!("{}/event", self.service),
                        source: cause(e),
                    });
                }
            }
        }
    }
}

/// The spin cap: [`SPIN_CAP`] unless [`SPIN_CAP_ENV`] sets it.
fn spin_cap() -> Duration {
    std::env::var(SPIN_CAP_ENV)
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(SPIN_CAP, Duration::from_micros)
}
