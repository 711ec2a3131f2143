//! How long a receiver spins before it blocks, learned from its own waits. A message
//! caught while spinning costs no wake-up; a wait too long to catch costs no spinning.

use std::time::Duration;

/// The spin budget of one receiver: a little more than its typical wait when that is
/// short enough to catch, nothing when it is not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spin {
    /// Longest it ever spins; zero: it always blocks at once.
    cap: Duration,
    /// Moving average of its waits, µs.
    typical_us: f64,
}

/// Weight of the newest wait in the moving average.
const NEWEST: f64 = 0.125;
/// Spinning covers the typical wait times this, plus [`SLACK_US`].
const MARGIN: f64 = 1.5;
/// Spinning covers a few µs more than the margin, for waits of nearly nothing.
const SLACK_US: f64 = 10.0;

impl Spin {
    /// A receiver that spins at most `cap`, starting as if its waits were short.
    pub fn new(cap: Duration) -> Self {
        Self {
            cap,
            typical_us: 0.0,
        }
    }

    /// A receiver that never spins (one off the critical path).
    pub fn never() -> Self {
        Self::new(Duration::ZERO)
    }

    /// How long to spin before blocking on the next wait.
    pub fn budget(&self) -> Duration {
        // The slack makes `want` positive, so a zero cap never spins.
        let want = Duration::from_secs_f64((self.typical_us * MARGIN + SLACK_US) / 1e6);
        if want > self.cap {
            Duration::ZERO
        } else {
            want
        }
    }

    /// Learns from one wait: how long it took until the message was there.
    pub fn observe(&mut self, waited: Duration) {
        let us = waited.as_secs_f64() * 1e6;
        self.typical_us += NEWEST * (us - self.typical_us);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn learned(cap_us: u64, wait_us: u64) -> Spin {
        let mut s = Spin::new(Duration::from_micros(cap_us));
        for _ in 0..100 {
            s.observe(Duration::from_micros(wait_us));
        }
        s
    }

    #[test]
    fn short_waits_are_spun_for_a_little_longer_than_they_last() {
        let b = learned(400, 100).budget();
        assert!(
            b > Duration::from_micros(100) && b <= Duration::from_micros(400),
            "{b:?}"
        );
    }

    #[test]
    fn waits_longer_than_the_cap_block_at_once() {
        assert_eq!(learned(400, 2_000).budget(), Duration::ZERO);
    }

    #[test]
    fn a_receiver_that_never_spins_blocks_at_once_whatever_it_saw() {
        let mut s = Spin::never();
        s.observe(Duration::from_micros(1));
        assert_eq!(s.budget(), Duration::ZERO);
    }

    #[test]
    fn the_budget_follows_a_change_of_pace() {
        let mut s = learned(400, 2_000);
        for _ in 0..60 {
            s.observe(Duration::from_micros(50));
        }
        assert!(s.budget() > Duration::ZERO, "{:?}", s.budget());
    }
}
