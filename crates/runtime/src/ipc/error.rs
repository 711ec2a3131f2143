//! What can go wrong opening, sending and receiving, and whether it is a stop.

use std::time::Duration;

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
pub(super) fn cause(e: impl std::error::Error + Send + Sync + 'static) -> Cause {
    Box::new(e)
}

/// Maps a port-creation failure to [`OpenError::Port`].
pub(super) fn port_error<E: std::error::Error + Send + Sync + 'static>(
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
