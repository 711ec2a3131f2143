//! The publishing port: an [`Outbox`] fills its messages in place in shared memory.

use super::error::{SendError, cause};
use crate::messages::Message;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::sample_mut::SampleMut;

/// A message that can cross the transport (for code generic over inboxes).
pub trait Payload: Message + ZeroCopySend + std::fmt::Debug {}
impl<T: Message + ZeroCopySend + std::fmt::Debug> Payload for T {}

/// A publisher that fills its messages in place in shared memory.
pub struct Outbox<T: Message + ZeroCopySend + std::fmt::Debug> {
    pub(super) publisher: Publisher<ipc::Service, T, ()>,
    pub(super) notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    pub(super) service: String,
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

/// A loaned message, filled in shared memory before it is sent.
pub type Loan<T> = SampleMut<ipc::Service, T, ()>;
