//! Starting, watching and stopping the actors of a run, as OS processes or as
//! threads: the one place that spawns them and sends them signals.

use crate::codelet::BoxError;
use crate::graph::Actor;
use crate::ipc::{Endpoint, Inbox, ReceiveError};
use crate::messages::{Hello, Message};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use std::process::Child;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Why the actors could not be started or stopped.
#[derive(Debug, thiserror::Error)]
pub enum SuperviseError {
    /// A process or thread could not be started.
    #[error("cannot start the {actor} actor: {source}")]
    Spawn {
        /// Which actor.
        actor: &'static str,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Not every actor said hello in time.
    #[error("the actors did not all start within {timeout:?} (up: {up:?})")]
    Startup {
        /// How long the launcher waited.
        timeout: Duration,
        /// The actors that did.
        up: Vec<&'static str>,
    },
    /// An actor ended before every actor had said hello.
    #[error("an actor ended before all had started (up: {up:?})")]
    DiedStarting {
        /// The actors that had said hello.
        up: Vec<&'static str>,
    },
    /// A signal could not be sent.
    #[error("cannot send {signal} to pid {pid}: {source}")]
    Signal {
        /// The signal.
        signal: Signal,
        /// The process.
        pid: u32,
        /// What the OS said.
        source: nix::Error,
    },
    /// The launcher died as this actor started.
    #[error("the launcher that started this actor is gone")]
    Orphaned,
    /// The transport failed while waiting (kept as the source, not see-through, so
    /// that a stop among the causes is found: a transparent variant skips its error).
    #[error("waiting for the actors to start")]
    Receive(#[from] ReceiveError),
    /// A thread actor's body failed.
    #[error("the {actor} actor failed")]
    Thread {
        /// Which actor.
        actor: &'static str,
        /// Why.
        source: BoxError,
    },
    /// A thread actor panicked.
    #[error("the {actor} actor's thread panicked")]
    Panicked {
        /// Which actor.
        actor: &'static str,
    },
}

/// A thread actor's body: runs `actor` until the flag is set.
pub type ThreadBody = Arc<dyn Fn(Actor, &AtomicBool) -> Result<(), BoxError> + Send + Sync>;

/// How to start the actors.
pub enum Spawn<'a> {
    /// One OS process per actor, started by this function.
    Processes(&'a dyn Fn(Actor) -> std::io::Result<Child>),
    /// One thread per actor, running this body.
    Threads(ThreadBody),
}

/// The started actors of a run.
pub enum Actors {
    /// OS processes.
    Processes(Vec<Child>),
    /// Threads, and the flag that stops them.
    Threads(
        Vec<(Actor, std::thread::JoinHandle<Result<(), BoxError>>)>,
        Arc<AtomicBool>,
    ),
}

/// How long processes get between SIGTERM and SIGKILL.
const GRACE: Duration = Duration::from_secs(5);

/// Sends `signal` to `pid`; a process that is already gone is not an error.
pub fn signal(pid: u32, signal: Signal) -> Result<(), SuperviseError> {
    let raw = i32::try_from(pid).unwrap_or(i32::MAX);
    match kill(Pid::from_raw(raw), signal) {
        Ok(()) | Err(nix::Error::ESRCH) => Ok(()),
        Err(source) => Err(SuperviseError::Signal {
            signal,
            pid,
            source,
        }),
    }
}

impl Actors {
    /// Starts `actors`.
    pub fn spawn(how: &Spawn<'_>, actors: &[Actor]) -> Result<Self, SuperviseError> {
        match how {
            Spawn::Processes(command) => {
                let mut children = Vec::new();
                for &a in actors {
                    match command(a) {
                        Ok(c) => children.push(c),
                        Err(source) => {
                            Actors::Processes(children).stop();
                            return Err(SuperviseError::Spawn {
                                actor: a.name(),
                                source,
                            });
                        }
                    }
                }
                Ok(Actors::Processes(children))
            }
            Spawn::Threads(body) => {
                let flag = Arc::new(AtomicBool::new(false));
                let mut handles = Vec::new();
                for &a in actors {
                    let (body, f) = (Arc::clone(body), Arc::clone(&flag));
                    let h = std::thread::Builder::new()
                        .name(a.name().into())
                        .stack_size(32 << 20)
                        .spawn(move || body(a, &f))
                        .map_err(|source| SuperviseError::Spawn {
                            actor: a.name(),
                            source,
                        })?;
                    handles.push((a, h));
                }
                Ok(Actors::Threads(handles, flag))
            }
        }
    }

    /// Waits until every one of `actors` has said hello on `hellos`.
    pub fn wait_until_up(
        &mut self,
        launcher: &Endpoint,
        hellos: &Inbox<Hello>,
        actors: &[Actor],
        timeout: Duration,
    ) -> Result<(), SuperviseError> {
        let mut up: Vec<Actor> = Vec::new();
        let deadline = Instant::now() + timeout;
        while actors.iter().any(|a| !up.contains(a)) {
            let up_names = || up.iter().map(|a| a.name()).collect();
            if self.any_dead() {
                return Err(SuperviseError::DiedStarting { up: up_names() });
            }
            if Instant::now() > deadline {
                return Err(SuperviseError::Startup {
                    timeout,
                    up: up_names(),
                });
            }
            match hellos.receive_timeout(launcher, Duration::from_millis(100), None) {
                // An episode's hello is an earlier incarnation's, not a start.
                Ok(h) if h.check().is_ok() && h.header.episode == 0 => {
                    up.extend(Actor::from_code(h.actor));
                }
                Ok(_) | Err(ReceiveError::Timeout { .. }) => {}
                Err(e) => return Err(e.into()),
            }
        }
        Ok(())
    }

    /// Whether one of them has ended (died, or a thread returned).
    pub fn any_dead(&mut self) -> bool {
        match self {
            Actors::Processes(children) => children
                .iter_mut()
                .any(|c| !matches!(c.try_wait(), Ok(None))),
            Actors::Threads(handles, _) => handles.iter().any(|(_, h)| h.is_finished()),
        }
    }

    /// Process ids, for tests that kill an actor (none for threads).
    pub fn pids(&self) -> Vec<u32> {
        match self {
            Actors::Processes(c) => c.iter().map(Child::id).collect(),
            Actors::Threads(..) => Vec::new(),
        }
    }

    /// Stops them all: SIGTERM and a grace period for processes, the stop flag for
    /// threads; then SIGKILL for whatever is left. Returns the threads' errors.
    pub fn stop(mut self) -> Vec<SuperviseError> {
        self.halt()
    }

    /// [`Actors::stop`] on what is still running; dropping does it too, so that no
    /// early return leaves an actor behind.
    fn halt(&mut self) -> Vec<SuperviseError> {
        match self {
            Actors::Processes(children) => {
                let mut children = std::mem::take(children);
                for c in &children {
                    if let Err(e) = signal(c.id(), Signal::SIGTERM) {
                        tracing::warn!("{e}");
                    }
                }
                let deadline = Instant::now() + GRACE;
                for c in &mut children {
                    while matches!(c.try_wait(), Ok(None)) && Instant::now() < deadline {
                        std::thread::sleep(Duration::from_millis(10));
                    }
                    // Already exited is fine; the wait reaps it either way.
                    let _ = c.kill();
                    let _ = c.wait();
                }
                Vec::new()
            }
            Actors::Threads(handles, flag) => {
                flag.store(true, Ordering::SeqCst);
                std::mem::take(handles)
                    .into_iter()
                    .filter_map(|(a, h)| match h.join() {
                        Ok(Ok(())) => None,
                        Ok(Err(source)) => Some(SuperviseError::Thread {
                            actor: a.name(),
                            source,
                        }),
                        Err(_) => Some(SuperviseError::Panicked { actor: a.name() }),
                    })
                    .collect()
            }
        }
    }
}

impl Drop for Actors {
    fn drop(&mut self) {
        for e in self.halt() {
            tracing::warn!("{e}");
        }
    }
}

/// Makes this actor process get SIGTERM when the launcher that started it (its
/// parent) dies, even by `kill -9`, so that no actor outlives its run.
pub fn stop_with_launcher() -> Result<(), SuperviseError> {
    let launcher = std::os::unix::process::parent_id();
    nix::sys::prctl::set_pdeathsig(Signal::SIGTERM).map_err(|source| SuperviseError::Signal {
        signal: Signal::SIGTERM,
        pid: std::process::id(),
        source,
    })?;
    // A launcher that died before the call re-parented this process: no signal comes.
    if std::os::unix::process::parent_id() != launcher {
        return Err(SuperviseError::Orphaned);
    }
    Ok(())
}
