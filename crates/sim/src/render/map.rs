//! Where a buffer's asynchronous map stands, as its callback last set it: shared by
//! the readback, mapped for reading each frame, and the upload's staging buffer,
//! mapped for writing again after each frame.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

const UNMAPPED: u8 = 0;
const MAPPED: u8 = 1;
const FAILED: u8 = 2;

/// A buffer's map state, set by the callback of its last `map_async`.
#[derive(Debug, Clone)]
pub(super) struct MapState(Arc<AtomicU8>);

impl MapState {
    /// The state of a buffer made mapped (`mapped_at_creation`) or not.
    pub fn new(mapped: bool) -> Self {
        Self(Arc::new(AtomicU8::new(if mapped {
            MAPPED
        } else {
            UNMAPPED
        })))
    }

    /// Asks for all of `buffer` to be mapped in `mode`; the device's next wait maps
    /// it and sets the state.
    pub fn request(&self, buffer: &wgpu::Buffer, mode: wgpu::MapMode) {
        self.0.store(UNMAPPED, Ordering::Release);
        let state = Arc::clone(&self.0);
        buffer.slice(..).map_async(mode, move |r| {
            state.store(if r.is_ok() { MAPPED } else { FAILED }, Ordering::Release);
        });
    }

    /// Records that the buffer was unmapped.
    pub fn unmapped(&self) {
        self.0.store(UNMAPPED, Ordering::Release);
    }

    /// Whether the last map succeeded and the buffer is still mapped.
    pub fn is_mapped(&self) -> bool {
        self.0.load(Ordering::Acquire) == MAPPED
    }
}
