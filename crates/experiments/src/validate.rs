//! `marta validate`: the paper's eight validation experiments. Each runs its episodes
//! with the trained memory frozen (ε = 0, no learning), in lockstep, and measures from
//! the object-id mask (ground truth the agent never sees):
//!
//! - **on-target**: the share of steps whose winner's 16×16 block holds at least one
//!   Pioneer pixel;
//! - **on-target in view**: the same share, over the steps in which the Pioneer is
//!   visible at all;
//! - **in-view**: the share of steps in which any Pioneer pixel is visible;
//! - **follow**: the share of steps with the Pioneer in view, counted from the first
//!   step at which it had left the field of view (NaN when it never left).
//!
//! Each scenario file (`configs/validate/*.toml`) names the metric its expected
//! behaviour is judged on and the threshold, chosen before any run. Every experiment
//! also runs two baselines on the same scenario and seeds, a uniformly random policy
//! and an empty memory (greedy on fresh rows); "as expected" needs the threshold and a
//! margin (`expect.margin`, 0.05 unless the file says otherwise) over both.

use crate::InputError;
use crate::config::{ConfigError, StageConfig};
use crate::viz::write_atomic;
use anyhow::{Context, Result};
use marta_cognition::Mode;
use marta_cognition::memory::ProceduralMemory;
use marta_runtime::messages::salience_flags;
use marta_sim::object_id;
use marta_vocab::Stage;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The Pioneer of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioPioneer {
    /// `[x, y, heading]`.
    pub start: [f32; 3],
    /// m/s (0: fixed).
    pub speed: f32,
}

/// Which metric judges an experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Winner on the Pioneer, over all steps.
    OnTarget,
    /// Winner on the Pioneer, over the steps it is visible.
    OnTargetInView,
    /// Pioneer visible.
    InView,
    /// Pioneer visible after it first left the view.
    Follow,
}

/// The expected behaviour as a threshold on one metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expectation {
    /// The metric.
    pub metric: Metric,
    /// Pass when the metric is at least this.
    pub at_least: Option<f64>,
    /// Pass when the metric is at most this.
    pub at_most: Option<f64>,
    /// How far the learned memory must beat both baselines on the metric.
    #[serde(default = "default_margin")]
    pub margin: f64,
}

fn default_margin() -> f64 {
    0.05
}

/// Who acts in a validation experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// The trained memory, frozen and greedy.
    Learned,
    /// Uniformly random actions (a baseline).
    Random,
    /// An empty memory, greedy on fresh rows (a baseline).
    Empty,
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
    /// What counts as the expected behaviour.
    pub expect: Expectation,
}

/// The metrics of one experiment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// On-target share.
    pub on_target: f64,
    /// On-target share while in view.
    pub on_target_in_view: f64,
    /// In-view share.
    pub in_view: f64,
    /// Follow share (NaN if the Pioneer never left the view).
    pub follow: f64,
    /// Mean steps per episode.
    pub mean_steps: f64,
}

impl Metrics {
    fn get(&self, m: Metric) -> f64 {
        match m {
            Metric::OnTarget => self.on_target,
            Metric::OnTargetInView => self.on_target_in_view,
            Metric::InView => self.in_view,
            Metric::Follow => self.follow,
        }
    }
}

/// One experiment's outcome.
#[derive(Debug, Clone)]
pub struct Verdict {
    /// The scenario.
    pub scenario: Scenario,
    /// What was measured with the learned memory.
    pub metrics: Metrics,
    /// The same with the random policy.
    pub random: Metrics,
    /// The same with an empty memory.
    pub empty: Metrics,
    /// Whether the expectation holds, by threshold and margin over both baselines.
    pub pass: bool,
}

impl Verdict {
    /// Judges the learned memory's metrics against the threshold and the baselines.
    pub fn judge(scenario: Scenario, metrics: Metrics, random: Metrics, empty: Metrics) -> Self {
        let e = &scenario.expect;
        let (v, r, m) = (
            metrics.get(e.metric),
            random.get(e.metric),
            empty.get(e.metric),
        );
        // A baseline without a value (NaN) sets no bar.
        let beats = |b: f64, better: &dyn Fn(f64, f64) -> bool| b.is_nan() || better(v, b);
        let pass = !v.is_nan()
            && e.at_least.is_none_or(|t| v >= t)
            && e.at_most.is_none_or(|t| v <= t)
            && if e.at_most.is_some() {
                let lower = |a: f64, b: f64| a <= b - e.margin;
                beats(r, &lower) && beats(m, &lower)
            } else {
                let higher = |a: f64, b: f64| a >= b + e.margin;
                beats(r, &higher) && beats(m, &higher)
            };
        Self {
            scenario,
            metrics,
            random,
            empty,
            pass,
        }
    }
}

/// A scenario file and its stage, from `base` (a trained run's own stage file, so that
/// its settings carry over) or else from the file the scenario names.
fn load_scenario(path: &Path, base: Option<&Path>) -> Result<(Scenario, StageConfig), ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let s: Scenario = toml::from_str(&text).map_err(|e| ConfigError::Parse {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    })?;
    let named = path.parent().unwrap_or(Path::new(".")).join(&s.stage);
    let mut stage = StageConfig::load(base.unwrap_or(&named))?;
    if base.is_some() {
        let wanted = StageConfig::load(&named)?.stage;
        if stage.stage != wanted {
            return Err(ConfigError::Invalid {
                path: path.to_path_buf(),
                reason: marta_sim::InvalidValue::new(
                    "stage",
                    format!(
                        "the run's file is stage {}, the scenario stage {wanted}",
                        stage.stage
                    ),
                ),
            });
        }
    }
    stage.world.pioneer.start = Some(s.pioneer.start);
    stage.world.pioneer.speed = s.pioneer.speed;
    stage.cognition.max_steps = s.max_steps;
    stage.training.episodes = s.episodes;
    stage.validate().map_err(|reason| ConfigError::Invalid {
        path: path.to_path_buf(),
        reason,
    })?;
    Ok((s, stage))
}

/// Reads and checks a scenario file and the stage file it names.
pub fn check_scenario(path: &Path) -> Result<Scenario, ConfigError> {
    load_scenario(path, None).map(|(s, _)| s)
}

/// The memory to test for `stage`, from a run folder (a curriculum's or a stage's) or
/// a memory file.
pub fn memory_for(source: &Path, stage: Stage) -> Result<Option<PathBuf>> {
    if source.is_file() {
        let m = ProceduralMemory::load(source).map_err(|e| InputError(e.to_string()))?;
        return Ok((m.stage() == stage).then(|| source.to_path_buf()));
    }
    if !source.is_dir() {
        return Err(InputError(format!(
            "{}: neither a run folder nor a memory file",
            source.display()
        ))
        .into());
    }
    let name = format!("stage{stage}.qmem");
    let candidates = [
        source
            .join(if stage == Stage::One {
                "stage1".into()
            } else {
                format!("reuse-stage{stage}")
            })
            .join(&name),
        source.join(&name),
    ];
    Ok(candidates.into_iter().find(|p| p.exists()))
}

/// Runs one experiment with `policy` (for `Learned`, `memory` frozen).
pub fn run_experiment(
    scenario: &Scenario,
    stage: &StageConfig,
    memory: &Path,
    policy: Policy,
) -> Result<Metrics> {
    let (m, mode) = match policy {
        Policy::Learned => (
            ProceduralMemory::load_for_stage(memory, stage.stage)
                .map_err(|e| InputError(e.to_string()))?,
            Mode::Test,
        ),
        Policy::Empty => (
            ProceduralMemory::new(stage.stage, stage.stage.actions()),
            Mode::Test,
        ),
        Policy::Random => (
            ProceduralMemory::new(stage.stage, stage.stage.actions()),
            Mode::Random,
        ),
    };
    let mut lockstep = crate::train::inproc_agent(stage, m, mode)?;
    let (mut steps, mut on, mut visible, mut on_visible) = (0u64, 0u64, 0u64, 0u64);
    let (mut after_left, mut visible_after_left) = (0u64, 0u64);
    for episode in 1..=scenario.episodes {
        let seed =
            marta_cognition::episode_seed(stage.training.seed ^ 0xA11D, stage.stage, episode);
        let mut left = false;
        let mut bad = None;
        lockstep.run_episode(episode, seed, |log, frame, sal| {
            if log.end != 0 || bad.is_some() {
                return;
            }
            let (seen, target) = match ground_truth(frame, sal) {
                Ok(t) => t,
                Err(e) => {
                    bad = Some(e);
                    return;
                }
            };
            steps += 1;
            on += u64::from(target);
            visible += u64::from(seen);
            on_visible += u64::from(target && seen);
            if !seen {
                left = true;
            }
            if left {
                after_left += 1;
                visible_after_left += u64::from(seen);
            }
        })?;
        if let Some(e) = bad {
            return Err(e.into());
        }
    }
    let share = |a: u64, b: u64| {
        if b == 0 {
            f64::NAN
        } else {
            a as f64 / b as f64
        }
    };
    Ok(Metrics {
        on_target: share(on, steps),
        on_target_in_view: share(on_visible, visible),
        in_view: share(visible, steps),
        follow: share(visible_after_left, after_left),
        mean_steps: steps as f64 / f64::from(scenario.episodes.max(1)),
    })
}

/// Runs the experiments in `dir` whose names match `which` (`all` or e.g. `1A`).
pub fn run(source: &Path, dir: &Path, which: &str, episodes: Option<u32>) -> Result<Vec<Verdict>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read the scenario folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut verdicts = Vec::new();
    let mut matched = false;
    for f in files {
        let (scenario, named) = load_scenario(&f, None)?;
        if which != "all" && !scenario.experiment.eq_ignore_ascii_case(which) {
            continue;
        }
        matched = true;
        let Some(memory) = memory_for(source, named.stage)? else {
            tracing::warn!(experiment = %scenario.experiment, stage = named.stage.number(), "no memory for this stage; skipped");
            continue;
        };
        // A run folder's memory is tested under the settings it was trained with.
        let own = memory
            .parent()
            .map(|d| d.join("config.toml"))
            .filter(|p| source.is_dir() && p.exists());
        let (mut scenario, mut stage) = load_scenario(&f, own.as_deref())?;
        // Rendered on the backend that trained the memory (refused for another).
        if let Some(run) = memory.parent() {
            crate::run::pin_to_stored(&mut stage, run)?;
        }
        if let Some(e) = episodes {
            scenario.episodes = e;
            stage.training.episodes = e;
        }
        let measure = |p| run_experiment(&scenario, &stage, &memory, p);
        let (metrics, random, empty) = (
            measure(Policy::Learned)?,
            measure(Policy::Random)?,
            measure(Policy::Empty)?,
        );
        let v = Verdict::judge(scenario, metrics, random, empty);
        let value = v.metrics.get(v.scenario.expect.metric);
        tracing::info!(experiment = %v.scenario.experiment, pass = v.pass, value, "validated");
        verdicts.push(v);
    }
    if !matched {
        return Err(InputError(format!("no experiment `{which}` in {}", dir.display())).into());
    }
    Ok(verdicts)
}

/// A share with three decimals, or a dash when it has no value.
fn share(x: f64) -> String {
    if x.is_nan() {
        "—".to_string()
    } else {
        format!("{x:.3}")
    }
}

/// The verdicts as a Markdown table: the learned memory's metrics, then the judged
/// metric of the two baselines beside it.
pub fn table(verdicts: &[Verdict]) -> String {
    let mut s = String::from(
        "| exp | on-target | on-target in view | in-view | follow | mean steps | judged on | threshold | random | empty memory | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for v in verdicts {
        let e = &v.scenario.expect;
        let threshold = match (e.at_least, e.at_most) {
            (Some(a), _) => format!("≥ {a}, +{} over both", e.margin),
            (None, Some(b)) => format!("≤ {b}, −{} under both", e.margin),
            _ => "—".into(),
        };
        s += &format!(
            "| {} | {} | {} | {} | {} | {:.1} | {:?} | {} | {} | {} | {} |\n",
            v.scenario.experiment,
            share(v.metrics.on_target),
            share(v.metrics.on_target_in_view),
            share(v.metrics.in_view),
            share(v.metrics.follow),
            v.metrics.mean_steps,
            e.metric,
            threshold,
            share(v.random.get(e.metric)),
            share(v.empty.get(e.metric)),
            if v.pass {
                "**as expected**"
            } else {
                "not as expected"
            }
        );
    }
    s
}

/// One verdict as a row of `validation.csv`, for the study to read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerdictRow {
    /// `1A` … `3B`.
    pub experiment: String,
    /// The judged metric.
    pub metric: Metric,
    /// Its value with the learned memory.
    pub learned: f64,
    /// With the random policy.
    pub random: f64,
    /// With an empty memory.
    pub empty: f64,
    /// As expected.
    pub pass: bool,
}

impl From<&Verdict> for VerdictRow {
    fn from(v: &Verdict) -> Self {
        let m = v.scenario.expect.metric;
        Self {
            experiment: v.scenario.experiment.clone(),
            metric: m,
            learned: v.metrics.get(m),
            random: v.random.get(m),
            empty: v.empty.get(m),
            pass: v.pass,
        }
    }
}

/// Whether the Pioneer is in view, and whether it is under the winner's cell: the
/// ground truth of a step, from the id mask. A frame or winner that does not fit its
/// buffers is an error, not a slice out of range.
pub fn ground_truth(
    frame: &marta_runtime::Frame,
    sal: &marta_runtime::Salience,
) -> Result<(bool, bool), marta_runtime::MessageError> {
    frame.check_all()?;
    sal.check_all()?;
    let n = frame.pixels();
    let seen = frame.ids[..n].contains(&object_id::PIONEER);
    let target = sal.flags & salience_flags::WINNER != 0 && {
        let (w, h) = (frame.width as usize, frame.height as usize);
        let (kw, kh) = (w / 16, h / 16);
        let cell = sal.winner_cell as usize;
        let (r0, c0) = ((cell / 16) * kh, (cell % 16) * kw);
        (r0..r0 + kh).any(|y| frame.ids[y * w + c0..y * w + c0 + kw].contains(&object_id::PIONEER))
    };
    Ok((seen, target))
}

/// Where `marta validate <source>` writes its table, after locking the run folder
/// and checking that no table is there already (with `force`, an old one is moved to
/// `.old-<time>`): `<run>/validation.md`, or `<memory>.validation.md` beside a memory
/// file.
pub fn claim_table(
    source: &Path,
    force: bool,
) -> Result<(PathBuf, Option<crate::folder::FolderLock>)> {
    let (target, lock) = if source.is_dir() {
        (
            source.join("validation.md"),
            Some(crate::folder::lock(source)?),
        )
    } else {
        (source.with_extension("validation.md"), None)
    };
    for f in [target.clone(), target.with_extension("csv")] {
        if !f.exists() {
            continue;
        }
        if !force {
            return Err(InputError(format!(
                "{} exists; --force replaces it (the old one is kept as .old-<time>)",
                f.display()
            ))
            .into());
        }
        crate::folder::set_aside(&f)?;
    }
    Ok((target, lock))
}

/// Writes `validation.md` at `path` and `validation.csv` beside it.
pub fn write_table(path: &Path, verdicts: &[Verdict]) -> Result<()> {
    write_atomic(
        path,
        format!("# Validation\n\n{}", table(verdicts)).as_bytes(),
    )?;
    let mut w = csv::Writer::from_writer(Vec::new());
    for v in verdicts {
        w.serialize(VerdictRow::from(v))?;
    }
    write_atomic(&path.with_extension("csv"), &w.into_inner()?)
}

/// Reads a `validation.csv`.
pub fn read_rows(path: &Path) -> Result<Vec<VerdictRow>> {
    let mut r =
        csv::Reader::from_path(path).map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    r.deserialize()
        .map(|row| row.map_err(|e| InputError(format!("{}: {e}", path.display())).into()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(at_least: Option<f64>, at_most: Option<f64>) -> Scenario {
        Scenario {
            experiment: "X".into(),
            stage: "s.toml".into(),
            episodes: 1,
            max_steps: 10,
            pioneer: ScenarioPioneer {
                start: [0.0; 3],
                speed: 0.0,
            },
            expect: Expectation {
                metric: Metric::OnTarget,
                at_least,
                at_most,
                margin: 0.05,
            },
        }
    }

    fn on(v: f64) -> Metrics {
        Metrics {
            on_target: v,
            ..Metrics::default()
        }
    }

    #[test]
    fn as_expected_needs_the_threshold_and_a_margin_over_both_baselines() {
        let judge = |v, r, e| Verdict::judge(scenario(Some(0.3), None), on(v), on(r), on(e)).pass;
        assert!(judge(0.5, 0.2, 0.44));
        assert!(!judge(0.5, 0.2, 0.46), "too close to the empty memory");
        assert!(!judge(0.5, 0.47, 0.1), "too close to the random policy");
        assert!(!judge(0.25, 0.0, 0.0), "under the threshold");
        assert!(
            judge(0.5, f64::NAN, 0.1),
            "a baseline without a value sets no bar"
        );
        assert!(!judge(f64::NAN, 0.0, 0.0));
    }

    #[test]
    fn a_does_not_follow_experiment_must_stay_below_both_baselines() {
        let judge = |v, r, e| Verdict::judge(scenario(None, Some(0.3)), on(v), on(r), on(e)).pass;
        assert!(judge(0.1, 0.4, 0.2));
        assert!(
            !judge(0.1, 0.12, 0.4),
            "the random policy follows as little"
        );
        assert!(!judge(0.35, 0.9, 0.9), "over the threshold");
    }
}

/// A validation as `marta validate` and `marta.validate` ask for it.
#[derive(Debug, Clone)]
pub struct ValidateRequest {
    /// A run folder or a memory file.
    pub source: PathBuf,
    /// Which experiment: `1A` … `3B`, or `all`.
    pub experiment: String,
    /// The scenario folder.
    pub scenarios: PathBuf,
    /// Overrides the episodes per experiment.
    pub episodes: Option<u32>,
    /// Replace an existing table (the old one is moved aside).
    pub force: bool,
}

impl ValidateRequest {
    /// Runs the experiments and writes the table; returns where, and the verdicts.
    pub fn run(&self) -> Result<(PathBuf, Vec<Verdict>)> {
        let (target, _lock) = claim_table(&self.source, self.force)?;
        let verdicts = run(
            &self.source,
            &self.scenarios,
            &self.experiment,
            self.episodes,
        )?;
        write_table(&target, &verdicts)?;
        Ok((target, verdicts))
    }
}
