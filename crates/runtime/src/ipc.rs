//! The iceoryx2 transport (feature `ipc`): one node per actor, one publish-subscribe
//! service per message type, named after the run (`marta/<run>/<Message>`), so runs
//! and tests never collide. Only this module knows about iceoryx2.
//!
//! By port kind, one module each: the [`Outbox`] that publishes, the [`Inbox`] that
//! receives, the errors of both, and the clean-up of what dead nodes left; the
//! [`Endpoint`] that opens them is here.

mod cleanup;
mod error;
mod inbox;
mod outbox;

pub use cleanup::clean_dead_nodes;
pub use error::{Cause, IpcError, OpenError, ReceiveError, SendError, is_interrupted};
pub use inbox::{Inbox, Received};
pub use outbox::{Loan, Outbox, Payload};

use crate::graph::Actor;
use crate::messages::Message;
use crate::spin::Spin;
use error::{cause, port_error};
use iceoryx2::prelude::*;
use inbox::spin_cap;
use std::time::Duration;

/// The service name of message `T` in run `run`.
pub fn service_name<T: Message>(run: &str) -> String {
    format!("marta/{run}/{}", T::NAME.trim_start_matches("marta::"))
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

/// The most ports of one kind on a service: one per actor of the graph, so that any
/// of them may read or write a topic, and twice that in nodes.
const ACTORS: usize = crate::graph::GRAPH.len();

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
            .max_publishers(ACTORS)
            .max_subscribers(ACTORS)
            .max_nodes(2 * ACTORS)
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
            .max_notifiers(ACTORS)
            .max_listeners(ACTORS)
            .max_nodes(2 * ACTORS)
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
