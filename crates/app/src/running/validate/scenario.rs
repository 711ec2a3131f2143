//! Scenario files: the Pioneer, the judged measures with their thresholds and baselines, the policies, and the loader.

use super::*;

/// A scenario file and its stage, from `base` (a trained run's own stage file, so that
/// its settings carry over) or else from the file the scenario names.
pub(super) fn load_scenario(
    path: &Path,
    base: Option<&Path>,
) -> Result<(Scenario, StageConfig), ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let s: Scenario = toml::from_str(&text).map_err(|source| ConfigError::Toml {
        path: path.to_path_buf(),
        source,
    })?;
    let named = path.parent().unwrap_or(Path::new(".")).join(&s.stage);
    let mut stage = StageConfig::load(base.unwrap_or(&named))?;
    if base.is_some() {
        let wanted = StageConfig::load(&named)?.stage;
        if stage.stage != wanted {
            return Err(ConfigError::Invalid {
                path: path.to_path_buf(),
                reason: InvalidValue::new(
                    "stage",
                    format!(
                        "the run's file is stage {}, the scenario stage {wanted}",
                        stage.stage
                    ),
                ),
            });
        }
    }
    s.check(stage.stage)
        .map_err(|reason| ConfigError::Invalid {
            path: path.to_path_buf(),
            reason,
        })?;
    stage.world.pioneer.start = Some(s.pioneer.start);
    stage.world.pioneer.speed = s.pioneer.speed;
    stage.world.pioneer.jitter = s.pioneer.jitter;
    stage.world.pioneer.route = s.pioneer.route.clone();
    stage.cognition.max_steps = s.max_steps;
    stage.training.episodes = s.episodes;
    // A scenario's own keys are named as the scenario names them.
    stage.validate().map_err(|reason| ConfigError::Invalid {
        path: path.to_path_buf(),
        reason: scenario_key(reason),
    })?;
    Ok((s, stage))
}

/// A stage key that the scenario sets, renamed to the scenario's key
/// (`world.pioneer.jitter[1]` → `pioneer.jitter[1]`).
pub(super) fn scenario_key(mut e: InvalidValue) -> InvalidValue {
    for (stage, own) in [
        ("world.pioneer.start", "pioneer.start"),
        ("world.pioneer.speed", "pioneer.speed"),
        ("world.pioneer.jitter", "pioneer.jitter"),
        ("world.pioneer.route", "pioneer.route"),
        ("cognition.max_steps", "max_steps"),
    ] {
        if let Some(rest) = e.key.strip_prefix(stage) {
            e.key = format!("{own}{rest}");
        }
    }
    e
}

/// Reads and checks a scenario file and the stage file it names.
pub fn check_scenario(path: &Path) -> Result<Scenario, ConfigError> {
    load_scenario(path, None).map(|(s, _)| s)
}

/// A baseline a criterion compares the learned memory with: `random`, or `stage<k>`,
/// the memory of an earlier stage k, grown to the stage's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Baseline {
    /// Uniformly random actions.
    Random,
    /// An earlier stage's memory.
    Earlier(Stage),
}

impl Baseline {
    /// The policy it names.
    pub fn policy(self) -> Policy {
        match self {
            Self::Random => Policy::Random,
            Self::Earlier(s) => Policy::Earlier(s),
        }
    }
}

impl TryFrom<String> for Baseline {
    type Error = String;
    fn try_from(name: String) -> Result<Self, String> {
        if name == "random" {
            return Ok(Self::Random);
        }
        let earlier = Stage::EARLIER.iter().map(|&s| Self::Earlier(s));
        earlier
            .clone()
            .find(|b| String::from(*b) == name)
            .ok_or_else(|| {
                let names: Vec<String> =
                    earlier.map(|b| format!("`{}`", String::from(b))).collect();
                format!("`{name}`: use `random` or one of {}", names.join(", "))
            })
    }
}

impl From<Baseline> for String {
    fn from(b: Baseline) -> String {
        match b {
            Baseline::Random => "random".to_string(),
            Baseline::Earlier(s) => format!("stage{s}"),
        }
    }
}

/// One judged measure: its threshold, its comparisons and why the threshold is where
/// it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    /// The measure, as a mean over the episodes that give it a value.
    pub measure: Measure,
    /// Holds when the mean is at least this (and comparisons expect more).
    pub at_least: Option<f64>,
    /// Holds when the mean is at most this (and comparisons expect less).
    pub at_most: Option<f64>,
    /// Policies whose same measure, paired by episode seed, the learned memory must
    /// beat.
    #[serde(default)]
    pub against: Vec<Baseline>,
    /// Another measure of the same episodes the learned memory's must beat.
    pub versus: Option<Measure>,
    /// Why the threshold is where it is, in one line.
    pub reason: String,
}

impl Criterion {
    /// Whether the measure is expected high (`at_least`) rather than low.
    pub fn expects_more(&self) -> bool {
        self.at_most.is_none()
    }

    /// `≥ 0.5` or `≤ 0.3`.
    pub fn threshold(&self) -> String {
        match (self.at_least, self.at_most) {
            (Some(a), _) => format!("≥ {a}"),
            (None, Some(b)) => format!("≤ {b}"),
            _ => "—".into(),
        }
    }

    /// Whether `mean` lies on the expected side of the threshold.
    pub(super) fn meets(&self, mean: f64) -> bool {
        self.at_least.is_none_or(|t| mean >= t) && self.at_most.is_none_or(|t| mean <= t)
    }
}

/// Who acts in a validation experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// The trained memory, in test mode.
    Learned,
    /// Uniformly random actions (a baseline).
    Random,
    /// Always action 1, stay (a reference, never a bar to beat).
    Still,
    /// A control that turns the gaze onto the Pioneer, reading the ground truth.
    Tracker,
    /// A control that turns the gaze away from the Pioneer, reading the ground truth.
    Averter,
    /// An earlier stage's memory, grown to this stage's actions, in test mode.
    Earlier(Stage),
}

impl Policy {
    /// The two controls, in the order tables show them.
    pub const CONTROLS: [Policy; 2] = [Policy::Tracker, Policy::Averter];

    /// How tables name it.
    pub fn label(self) -> String {
        match self {
            Self::Learned => "learned".into(),
            Self::Random => "random".into(),
            Self::Still => "still (reference)".into(),
            Self::Tracker => "tracker (control, reads ground truth)".into(),
            Self::Averter => "averter (control, reads ground truth)".into(),
            Self::Earlier(s) => format!("stage {s} memory"),
        }
    }

    /// Its short name: `tracker`, `averter`, `random`, …
    pub fn name(self) -> String {
        match self {
            Self::Tracker => "tracker".into(),
            Self::Averter => "averter".into(),
            Self::Still => "still".into(),
            other => other.label(),
        }
    }

    /// Which way it turns the gaze, for the two controls.
    pub fn aim(self) -> Option<Aim> {
        match self {
            Self::Tracker => Some(Aim::Toward),
            Self::Averter => Some(Aim::Away),
            _ => None,
        }
    }
}

/// How a control is declared to come out on a judged measure's threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Its mean lies on the expected side of the threshold.
    Pass,
    /// Its mean lies on the other side.
    Fail,
}

impl Outcome {
    /// `passes` or `fails`.
    pub fn verb(self) -> &'static str {
        match self {
            Self::Pass => "passes",
            Self::Fail => "fails",
        }
    }
}

/// What the controls are declared to do on one judged measure, written before they
/// ran: a measure that detects what it claims lets the tracker and the averter
/// through on opposite sides of its threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expectation {
    /// A measure the scenario judges (its threshold is the bar).
    pub measure: Measure,
    /// The tracker's declared outcome (none: no expectation).
    pub tracker: Option<Outcome>,
    /// The averter's declared outcome (none: no expectation).
    pub averter: Option<Outcome>,
    /// Why, in one line.
    pub reason: String,
}

impl Expectation {
    /// The declared outcome of `policy` (a control), if any.
    pub fn of(&self, policy: Policy) -> Option<Outcome> {
        match policy {
            Policy::Tracker => self.tracker,
            Policy::Averter => self.averter,
            _ => None,
        }
    }
}

/// One scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// `1A` … `3B`.
    pub experiment: String,
    /// The stage file, relative to the scenario file.
    pub stage: PathBuf,
    /// Test episodes (100 in the paper).
    pub episodes: u32,
    /// Steps per episode at most (500).
    pub max_steps: u32,
    /// The Pioneer.
    pub pioneer: ScenarioPioneer,
    /// The judged measures; the experiment is as expected when all hold.
    pub judge: Vec<Criterion>,
    /// What the tracker and the averter are declared to do on the judged measures.
    #[serde(default)]
    pub controls: Vec<Expectation>,
}

impl Scenario {
    /// Checks the keys the stage file does not: the episodes, the steps and each
    /// criterion (one threshold, finite; comparisons with earlier stages only).
    pub fn check(&self, stage: Stage) -> Result<(), InvalidValue> {
        if self.experiment.trim().is_empty() {
            return Err(InvalidValue::new("experiment", "must not be empty"));
        }
        if !(1..=100_000).contains(&self.episodes) {
            return Err(InvalidValue::new(
                "episodes",
                format!("{} must lie in 1..=100000", self.episodes),
            ));
        }
        if !(1..=100_000).contains(&self.max_steps) {
            return Err(InvalidValue::new(
                "max_steps",
                format!("{} must lie in 1..=100000", self.max_steps),
            ));
        }
        if self.judge.is_empty() {
            return Err(InvalidValue::new(
                "judge",
                "at least one judged measure is needed",
            ));
        }
        self.judge
            .iter()
            .enumerate()
            .try_for_each(|(i, c)| check_criterion(i, c, stage))?;
        self.check_controls()
    }

    /// Checks the declared controls: each on a judged measure, once, with an outcome
    /// and a reason.
    fn check_controls(&self) -> Result<(), InvalidValue> {
        for (i, e) in self.controls.iter().enumerate() {
            let key = |k: &str| format!("controls[{i}].{k}");
            if !self.judge.iter().any(|c| c.measure == e.measure) {
                return Err(InvalidValue::new(
                    key("measure"),
                    format!("`{}` is not a judged measure", e.measure.name()),
                ));
            }
            if self.controls[..i].iter().any(|o| o.measure == e.measure) {
                return Err(InvalidValue::new(
                    key("measure"),
                    format!("`{}` is declared twice", e.measure.name()),
                ));
            }
            if e.tracker.is_none() && e.averter.is_none() {
                return Err(InvalidValue::new(
                    key("tracker"),
                    "declare the tracker's or the averter's outcome, pass or fail",
                ));
            }
            if e.reason.trim().is_empty() {
                return Err(InvalidValue::new(
                    key("reason"),
                    "say in one line why the controls should come out so",
                ));
            }
        }
        Ok(())
    }
}

/// Checks criterion `i`: one finite threshold, a reason, comparisons with earlier
/// stages only.
fn check_criterion(i: usize, c: &Criterion, stage: Stage) -> Result<(), InvalidValue> {
    let key = |k: &str| format!("judge[{i}].{k}");
    match (c.at_least, c.at_most) {
        (Some(_), Some(_)) | (None, None) => {
            return Err(InvalidValue::new(
                key("at_least"),
                "give exactly one of at_least and at_most",
            ));
        }
        (Some(t), None) | (None, Some(t)) if !t.is_finite() => {
            let k = if c.at_least.is_some() {
                "at_least"
            } else {
                "at_most"
            };
            return Err(InvalidValue::new(key(k), format!("{t} is not finite")));
        }
        _ => {}
    }
    if c.reason.trim().is_empty() {
        return Err(InvalidValue::new(
            key("reason"),
            "say in one line why the threshold is where it is",
        ));
    }
    if c.versus == Some(c.measure) {
        return Err(InvalidValue::new(
            key("versus"),
            "a measure cannot be compared with itself",
        ));
    }
    for b in &c.against {
        if let Policy::Earlier(s) = b.policy()
            && s >= stage
        {
            return Err(InvalidValue::new(
                key("against"),
                format!("the stage-{s} memory is not earlier than stage {stage}"),
            ));
        }
    }
    Ok(())
}

/// The Pioneer of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioPioneer {
    /// `[x, y, heading]`.
    pub start: [f32; 3],
    /// m/s (0: fixed).
    pub speed: f32,
    /// Per-episode jitter `[metres, degrees]` (`world.pioneer.jitter`).
    pub jitter: Option<[f32; 2]>,
    /// Waypoints it drives through (`world.pioneer.route`); absent: it wanders.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub route: Option<Vec<[f32; 2]>>,
}
