//! Ctrl-C and SIGTERM for the in-process runs and the study: the first request sets a
//! flag that the loops read between episodes, so a stopped run ends on a whole episode
//! and resumes from it.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Catches SIGINT and SIGTERM from now on (once per process).
pub fn catch() {
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            if let Err(e) = signal_hook::flag::register(s, Arc::clone(&flag)) {
                tracing::warn!(signal = s, error = %e, "cannot catch the signal");
            }
        }
        flag
    });
}

/// Whether a stop was requested since [`catch`].
pub fn requested() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::Relaxed))
}

/// Forgets a stop already handled, so that a later run in the same process (a
/// Python session) is not stopped by it.
pub fn clear() {
    if let Some(f) = FLAG.get() {
        f.store(false, Ordering::Relaxed);
    }
}
