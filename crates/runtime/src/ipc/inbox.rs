//! The receiving port: an [`Inbox`] checks its messages and waits for them, spinning
//! for a learned budget before it blocks.

use super::error::{ReceiveError, cause};
use super::{Endpoint, SPIN_CAP, SPIN_CAP_ENV};
use crate::messages::Message;
use crate::spin::Spin;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use std::time::{Duration, Instant};

/// A subscriber whose messages are checked for version and size on receipt.
pub struct Inbox<T: Message + ZeroCopySend + std::fmt::Debug> {
    pub(super) subscriber: Subscriber<ipc::Service, T, ()>,
    pub(super) listener: iceoryx2::port::listener::Listener<ipc::Service>,
    pub(super) service: String,
    pub(super) dropped: u64,
    pub(super) spin: std::cell::Cell<Spin>,
}

/// A received message, still in shared memory.
pub type Received<T> = Sample<ipc::Service, T, ()>;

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
pub(super) fn spin_cap() -> Duration {
    std::env::var(SPIN_CAP_ENV)
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(SPIN_CAP, Duration::from_micros)
}
