//! 95% percentile-bootstrap intervals of a mean: the uncertainty that a claim over
//! seeds and a validation verdict over episodes carry. The resampling is seeded, so an
//! interval is a pure function of its sample and its seed.

use rand::RngExt;
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Resamples drawn for one interval.
pub const RESAMPLES: usize = 10_000;
/// The interval's coverage.
pub const LEVEL: f64 = 0.95;

/// A sample's mean and the 95% bootstrap interval around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The sample's mean.
    pub mean: f64,
    /// The interval's lower end (the 2.5th percentile of the resampled means).
    pub low: f64,
    /// The interval's upper end (the 97.5th percentile).
    pub high: f64,
}

impl Interval {
    /// Whether the whole interval lies above zero.
    pub fn above_zero(&self) -> bool {
        self.low > 0.0
    }

    /// Whether the whole interval lies below zero.
    pub fn below_zero(&self) -> bool {
        self.high < 0.0
    }

    /// `+1.2 [0.3, 2.1]`, with `digits` decimals.
    pub fn show(&self, digits: usize) -> String {
        format!(
            "{:+.d$} [{:+.d$}, {:+.d$}]",
            self.mean,
            self.low,
            self.high,
            d = digits
        )
    }
}

/// The mean of `xs` with its 95% bootstrap interval (`RESAMPLES` resamples drawn from
/// `seed`); `None` for an empty sample or one with a NaN.
pub fn mean(xs: &[f64], seed: u64) -> Option<Interval> {
    if xs.is_empty() || xs.iter().any(|x| x.is_nan()) {
        return None;
    }
    let n = xs.len();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..RESAMPLES)
        .map(|_| (0..n).map(|_| xs[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * (RESAMPLES - 1) as f64).round() as usize).min(RESAMPLES - 1)];
    let tail = (1.0 - LEVEL) / 2.0;
    Some(Interval {
        mean: xs.iter().sum::<f64>() / n as f64,
        low: at(tail),
        high: at(1.0 - tail),
    })
}

/// The mean difference `a[i] − b[i]` of paired samples (the same seeds or episode
/// seeds on both sides) with its interval; `None` when the lengths differ.
pub fn paired(a: &[f64], b: &[f64], seed: u64) -> Option<Interval> {
    if a.len() != b.len() {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    mean(&d, seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_sample_has_a_point_interval() {
        let i = mean(&[2.5; 7], 1).unwrap();
        assert_eq!((i.mean, i.low, i.high), (2.5, 2.5, 2.5));
    }

    /// A sample of ±1 with known mean 0.2 and standard error √(0.96/n): the interval
    /// must be about mean ± 1.96 SE, and so exclude zero at n = 400 but not at n = 25.
    #[test]
    fn the_interval_matches_the_normal_approximation_on_a_known_case() {
        for (n, excludes) in [(400usize, true), (25, false)] {
            let xs: Vec<f64> = (0..n).map(|i| if i % 5 < 3 { 1.0 } else { -1.0 }).collect();
            let i = mean(&xs, 7).unwrap();
            assert!((i.mean - 0.2).abs() < 1e-12, "{i:?}");
            let half = 1.96 * (0.96 / n as f64).sqrt();
            assert!((i.low - (0.2 - half)).abs() < 0.25 * half, "n={n}: {i:?}");
            assert!((i.high - (0.2 + half)).abs() < 0.25 * half, "n={n}: {i:?}");
            assert_eq!(i.above_zero(), excludes, "n={n}: {i:?}");
        }
    }

    #[test]
    fn paired_differences_and_seeds_are_deterministic() {
        let a = [3.0, 4.0, 5.0, 6.0];
        let b = [1.0, 1.5, 2.0, 2.5];
        let i = paired(&a, &b, 3).unwrap();
        assert_eq!(i, paired(&a, &b, 3).unwrap());
        assert!(i.above_zero() && !i.below_zero());
        assert!((i.mean - 2.75).abs() < 1e-12);
        assert!(paired(&a, &b[..3], 3).is_none());
        assert!(mean(&[], 1).is_none());
        assert!(mean(&[1.0, f64::NAN], 1).is_none());
    }
}
