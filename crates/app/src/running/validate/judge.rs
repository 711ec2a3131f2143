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

/// One control on one declared measure, judged on the threshold alone (the
/// comparisons are the learned memory's).
#[derive(Debug, Clone)]
pub struct ControlCheck {
    /// The tracker or the averter.
    pub policy: Policy,
    /// The judged measure.
    pub measure: Measure,
    /// The outcome the scenario file declares.
    pub declared: Outcome,
    /// The control's mean with its interval (`None`: it did not run, or no episode
    /// gave the measure a value).
    pub mean: Option<Interval>,
    /// Whether its mean passed the threshold (`None`: no mean).
    pub observed: Option<Outcome>,
}

impl ControlCheck {
    /// Judges `policy`'s declared outcome `declared` on criterion `c`.
    pub fn judge(c: &Criterion, policy: Policy, declared: Outcome, others: &[Sample]) -> Self {
        let mean = others
            .iter()
            .find(|s| s.policy == policy)
            .and_then(|s| s.mean(c.measure));
        let observed = mean.map(|m| {
            if c.meets(m.mean) {
                Outcome::Pass
            } else {
                Outcome::Fail
            }
        });
        Self {
            policy,
            measure: c.measure,
            declared,
            mean,
            observed,
        }
    }

    /// Whether the control came out as declared.
    pub fn as_declared(&self) -> bool {
        self.observed == Some(self.declared)
    }
}

/// Every declared control outcome of `scenario`, judged on the samples.
fn judge_controls(scenario: &Scenario, others: &[Sample]) -> Vec<ControlCheck> {
    let mut checks = Vec::new();
    for e in &scenario.controls {
        let Some(c) = scenario.judge.iter().find(|c| c.measure == e.measure) else {
            continue;
        };
        for p in Policy::CONTROLS {
            if let Some(declared) = e.of(p) {
                checks.push(ControlCheck::judge(c, p, declared, others));
            }
        }
    }
    checks
}

/// One experiment's outcome.
#[derive(Debug, Clone)]
pub struct Verdict {
    /// The scenario.
    pub scenario: Scenario,
    /// The learned memory's episodes.
    pub learned: Sample,
    /// The baselines', the reference's and the controls' episodes (random, still,
    /// tracker, averter, earlier stages).
    pub others: Vec<Sample>,
    /// Each criterion, judged.
    pub checks: Vec<Check>,
    /// As expected: every criterion holds.
    pub pass: bool,
    /// Each declared control outcome, judged on its threshold.
    pub controls: Vec<ControlCheck>,
}

impl Verdict {
    /// Judges every criterion of `scenario` on the samples, and the controls'
    /// declared outcomes.
    pub fn judge(scenario: Scenario, learned: Sample, others: Vec<Sample>) -> Self {
        let checks: Vec<Check> = scenario
            .judge
            .iter()
            .map(|c| Check::judge(c, &learned, &others))
            .collect();
        let pass = !checks.is_empty() && checks.iter().all(|c| c.holds);
        let controls = judge_controls(&scenario, &others);
        Self {
            scenario,
            learned,
            others,
            checks,
            pass,
            controls,
        }
    }

    /// Whether every declared control outcome came out as declared (and one was
    /// declared).
    pub fn controls_as_declared(&self) -> bool {
        !self.controls.is_empty() && self.controls.iter().all(ControlCheck::as_declared)
    }

    /// The sample of `policy`, if it ran.
    pub fn sample(&self, policy: Policy) -> Option<&Sample> {
        std::iter::once(&self.learned)
            .chain(&self.others)
            .find(|s| s.policy == policy)
    }
}
