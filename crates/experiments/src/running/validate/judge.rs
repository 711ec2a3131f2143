//! Judging: each policy's sample, the paired bootstrap comparisons and the verdict of an experiment.

use super::*;

/// The episodes one policy ran on an experiment.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Who acted.
    pub policy: Policy,
    /// One entry per episode, in episode order (paired by episode seed across
    /// policies).
    pub episodes: Vec<Episode>,
}

impl Sample {
    /// The values of `m`, one per episode (NaN where an episode gives none).
    pub fn values(&self, m: Measure) -> Vec<f64> {
        self.episodes.iter().map(|e| m.of(e)).collect()
    }

    /// The mean of `m` over the episodes that give it a value, with its interval.
    pub fn mean(&self, m: Measure) -> Option<Interval> {
        let xs: Vec<f64> = self.values(m).into_iter().filter(|x| !x.is_nan()).collect();
        bootstrap::mean(&xs, BOOTSTRAP_SEED)
    }
}

/// The paired difference `a − b` over the episodes where both have a value.
pub(super) fn paired(a: &[f64], b: &[f64]) -> Option<Interval> {
    if a.len() != b.len() {
        return None;
    }
    let (x, y): (Vec<f64>, Vec<f64>) = a
        .iter()
        .zip(b)
        .filter(|(x, y)| !x.is_nan() && !y.is_nan())
        .map(|(x, y)| (*x, *y))
        .unzip();
    bootstrap::paired(&x, &y, BOOTSTRAP_SEED)
}

/// One comparison of a criterion: the learned memory's measure minus a baseline's
/// (or minus another measure of its own episodes).
#[derive(Debug, Clone)]
pub struct Comparison {
    /// What it is compared with: `random`, `stage 1 memory`, or a measure's name.
    pub against: String,
    /// The paired difference with its interval (`None`: nothing to compare with).
    pub difference: Option<Interval>,
    /// Whether the interval excludes zero in the expected direction.
    pub holds: bool,
}

/// One criterion, judged.
#[derive(Debug, Clone)]
pub struct Check {
    /// The criterion from the scenario file.
    pub criterion: Criterion,
    /// The learned memory's mean with its interval.
    pub learned: Option<Interval>,
    /// Its comparisons.
    pub comparisons: Vec<Comparison>,
    /// Whether the mean is on the expected side and every comparison holds.
    pub holds: bool,
}

impl Check {
    /// Judges `c` on the learned sample against the other samples.
    pub fn judge(c: &Criterion, learned: &Sample, others: &[Sample]) -> Self {
        let mean = learned.mean(c.measure);
        let own = learned.values(c.measure);
        let expected = |d: &Interval| {
            if c.expects_more() {
                d.above_zero()
            } else {
                d.below_zero()
            }
        };
        let mut comparisons = Vec::new();
        for b in &c.against {
            let p = b.policy();
            let difference = others
                .iter()
                .find(|s| s.policy == p)
                .and_then(|s| paired(&own, &s.values(c.measure)));
            comparisons.push(Comparison {
                against: p.label(),
                difference,
                holds: difference.as_ref().is_some_and(expected),
            });
        }
        if let Some(v) = c.versus {
            let difference = paired(&own, &learned.values(v));
            comparisons.push(Comparison {
                against: v.name().into(),
                difference,
                holds: difference.as_ref().is_some_and(expected),
            });
        }
        let holds = mean.is_some_and(|m| c.meets(m.mean)) && comparisons.iter().all(|k| k.holds);
        Self {
            criterion: c.clone(),
            learned: mean,
            comparisons,
            holds,
        }
    }
}

/// One experiment's outcome.
#[derive(Debug, Clone)]
pub struct Verdict {
    /// The scenario.
    pub scenario: Scenario,
    /// The learned memory's episodes.
    pub learned: Sample,
    /// The baselines' and the reference's episodes (random, still, earlier stages).
    pub others: Vec<Sample>,
    /// Each criterion, judged.
    pub checks: Vec<Check>,
    /// As expected: every criterion holds.
    pub pass: bool,
}

impl Verdict {
    /// Judges every criterion of `scenario` on the samples.
    pub fn judge(scenario: Scenario, learned: Sample, others: Vec<Sample>) -> Self {
        let checks: Vec<Check> = scenario
            .judge
            .iter()
            .map(|c| Check::judge(c, &learned, &others))
            .collect();
        let pass = !checks.is_empty() && checks.iter().all(|c| c.holds);
        Self {
            scenario,
            learned,
            others,
            checks,
            pass,
        }
    }

    /// The sample of `policy`, if it ran.
    pub fn sample(&self, policy: Policy) -> Option<&Sample> {
        std::iter::once(&self.learned)
            .chain(&self.others)
            .find(|s| s.policy == policy)
    }
}
