//! The verdicts as text: the Markdown table, `validation.csv`'s rows, where a table goes, and `marta validate`'s request.

use super::*;

/// A number with three decimals (one from 10 up), or a dash when it has no value.
pub(super) fn num(x: f64) -> String {
    if x.is_nan() {
        "—".to_string()
    } else if x.abs() >= 10.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.3}")
    }
}

/// A mean with its interval, `0.620 [0.520, 0.710]`.
pub(super) fn with_interval(i: Option<Interval>) -> String {
    i.map_or("—".into(), |i| {
        format!("{} [{}, {}]", num(i.mean), num(i.low), num(i.high))
    })
}

/// The mean of `m` over a sample, or a dash.
pub(super) fn mean_of(s: Option<&Sample>, m: Measure) -> String {
    num(s.and_then(|s| s.mean(m)).map_or(f64::NAN, |i| i.mean))
}

/// The comparisons of a check, `vs random −0.12 [−0.20, −0.05] ✓`.
pub(super) fn comparisons(c: &Check) -> String {
    if c.comparisons.is_empty() {
        return "—".into();
    }
    c.comparisons
        .iter()
        .map(|k| {
            format!(
                "vs {}: {} {}",
                k.against,
                k.difference.map_or("— (not run)".into(), |d| d.show(3)),
                if k.holds { "✓" } else { "✗" }
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

pub(super) fn verdict_word(pass: bool) -> &'static str {
    if pass {
        "**as expected**"
    } else {
        "not as expected"
    }
}

/// The controls' declared outcomes on `measure` (every measure: `None`), as they
/// came out: `tracker passes ✓, averter fails ✓`, or a dash when none is declared.
pub fn controls_line(v: &Verdict, measure: Option<Measure>) -> String {
    let shown: Vec<String> = v
        .controls
        .iter()
        .filter(|c| measure.is_none_or(|m| c.measure == m))
        .map(|c| {
            let on = if measure.is_none() {
                format!(" `{}`", c.measure.name())
            } else {
                String::new()
            };
            match (c.observed, c.as_declared()) {
                (Some(o), true) => format!("{} {}{on} ✓", c.policy.name(), o.verb()),
                (Some(o), false) => format!(
                    "{} {}{on} ✗ (declared: {})",
                    c.policy.name(),
                    o.verb(),
                    c.declared.verb()
                ),
                (None, _) => format!(
                    "{}{on}: no value ✗ (declared: {})",
                    c.policy.name(),
                    c.declared.verb()
                ),
            }
        })
        .collect();
    if shown.is_empty() {
        "—".into()
    } else {
        shown.join(", ")
    }
}

/// The three most taken of `actions` (counts by id − 1), `a<id> <share>%` each.
pub(crate) fn most_taken(actions: &[u64]) -> String {
    let total = actions.iter().sum::<u64>().max(1) as f64;
    let mut top: Vec<(usize, u64)> = actions.iter().copied().enumerate().collect();
    top.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let top: Vec<String> = top
        .iter()
        .take(3)
        .filter(|(_, n)| *n > 0)
        .map(|(i, n)| format!("a{} {:.0}%", i + 1, 100.0 * *n as f64 / total))
        .collect();
    top.join(", ")
}

/// The verdicts as Markdown: one row per judged measure (the learned memory's mean and
/// interval, the threshold, the baselines, the still reference, the controls, the
/// unseen share and the paired differences), then every policy's measures, then the
/// controls and the thresholds' reasons.
pub fn table(verdicts: &[Verdict]) -> String {
    // A column for each stage's memory that a later stage can be compared with.
    let earlier = Stage::EARLIER;
    let columns: String = earlier
        .iter()
        .map(|e| format!(" stage {e} memory |"))
        .collect();
    let mut s = format!(
        "| exp | judged on | threshold | learned [95%] | random |{columns} still (reference) | tracker (control, reads ground truth) | averter (control, reads ground truth) | controls | unseen | difference [95%] | holds | verdict |\n|{}\n",
        "---|".repeat(13 + earlier.len()),
    );
    for v in verdicts {
        let unseen = mean_of(Some(&v.learned), Measure::Unseen);
        for c in &v.checks {
            let m = c.criterion.measure;
            let memories: String = earlier
                .iter()
                .map(|e| format!(" {} |", mean_of(v.sample(Policy::Earlier(*e)), m)))
                .collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |{memories} {} | {} | {} | {} | {} | {} | {} | {} |",
                v.scenario.experiment,
                m.name(),
                c.criterion.threshold(),
                with_interval(c.learned),
                mean_of(v.sample(Policy::Random), m),
                mean_of(v.sample(Policy::Still), m),
                mean_of(v.sample(Policy::Tracker), m),
                mean_of(v.sample(Policy::Averter), m),
                controls_line(v, Some(m)),
                unseen,
                comparisons(c),
                if c.holds { "✓" } else { "✗" },
                verdict_word(v.pass),
            );
        }
    }
    s += &controls_section(verdicts);
    s += &causes(verdicts);
    s += "\nMeans over episodes, per policy (the still policy is a reference, never a bar to beat; the tracker and the averter are controls that read the ground truth):\n\n| exp | policy | episodes | steps | reward | synchrony | top-down paid | gaze error (°) | in cone | on-target | unseen |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for v in verdicts {
        for sample in std::iter::once(&v.learned).chain(&v.others) {
            let _ = write!(
                s,
                "| {} | {} | {} |",
                v.scenario.experiment,
                sample.policy.label(),
                sample.episodes.len()
            );
            for m in [
                Measure::Steps,
                Measure::Reward,
                Measure::Synchrony,
                Measure::TopDown,
                Measure::GazeError,
                Measure::InCone,
                Measure::OnTarget,
                Measure::Unseen,
            ] {
                let _ = write!(s, " {} |", mean_of(Some(sample), m));
            }
            s.push('\n');
        }
    }
    s += "\nThresholds, written before any trained memory was validated:\n\n";
    for v in verdicts {
        for c in &v.scenario.judge {
            let _ = writeln!(
                s,
                "- {} `{}` {}: {}",
                v.scenario.experiment,
                c.measure.name(),
                c.threshold(),
                c.reason
            );
        }
    }
    s
}

/// One line per experiment: whether each control came out as declared on its
/// threshold, and the reasons the scenario file gives.
fn controls_section(verdicts: &[Verdict]) -> String {
    let mut s = String::from(
        "\nControls, scripted policies that read the ground truth (the tracker turns the gaze onto the Pioneer, the averter away from it), judged on each threshold alone; a measure that detects what it claims lets them through on the sides declared before they ran:\n\n",
    );
    for v in verdicts {
        let mark = if v.controls_as_declared() {
            "✓"
        } else {
            "✗"
        };
        let _ = writeln!(
            s,
            "- {} controls {mark}: {}",
            v.scenario.experiment,
            controls_line(v, None)
        );
        for e in &v.scenario.controls {
            let _ = writeln!(s, "  - `{}`: {}", e.measure.name(), e.reason);
        }
    }
    s
}

/// For each experiment not as expected, what the learned memory did: how its episodes
/// ended, the last action before each failure, and the actions it took most.
fn causes(verdicts: &[Verdict]) -> String {
    let failing: Vec<&Verdict> = verdicts.iter().filter(|v| !v.pass).collect();
    if failing.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\nWhat the learned memory did in the experiments not as expected (how its episodes ended, the action before each failure, and its most taken actions):\n\n",
    );
    for v in failing {
        let eps = &v.learned.episodes;
        let mut ends = std::collections::BTreeMap::<&str, usize>::new();
        let mut before = std::collections::BTreeMap::<u8, usize>::new();
        let mut actions = [0u64; marta_vocab::MAX_ACTIONS];
        for e in eps {
            if let Some(end) = e.end {
                *ends.entry(end.name()).or_default() += 1;
                if let (true, Some(a)) = (end.is_failure(), e.last_action) {
                    *before.entry(a).or_default() += 1;
                }
            }
            for (t, n) in actions.iter_mut().zip(e.actions) {
                *t += u64::from(n);
            }
        }
        let top = most_taken(&actions);
        let tally = |m: Vec<(String, usize)>| {
            let mut m = m;
            m.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            m.iter()
                .map(|(k, n)| format!("{n} {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let ends = tally(ends.into_iter().map(|(k, n)| (k.to_string(), n)).collect());
        let before = tally(
            before
                .into_iter()
                .map(|(a, n)| (format!("a{a}"), n))
                .collect(),
        );
        let _ = writeln!(
            s,
            "- {}: of {} episodes, {}; before a failure: {}; most taken: {}.",
            v.scenario.experiment,
            eps.len(),
            if ends.is_empty() {
                "no ending recorded".into()
            } else {
                ends
            },
            if before.is_empty() {
                "no failure".into()
            } else {
                before
            },
            top
        );
    }
    s
}

/// One verdict as a row of `validation.csv`, for the study to read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerdictRow {
    /// `1A` … `3B`.
    pub experiment: String,
    /// The judged measures with their thresholds, `early ≥ 0.5; alternates ≥ 0.5`.
    pub judged: String,
    /// The first judged measure's mean with the learned memory.
    pub learned: f64,
    /// With the random policy.
    pub random: f64,
    /// With the still policy (a reference).
    pub still: f64,
    /// With the tracker (a control that reads the ground truth).
    #[serde(default = "no_value")]
    pub tracker: f64,
    /// With the averter (a control that reads the ground truth).
    #[serde(default = "no_value")]
    pub averter: f64,
    /// The controls' declared outcomes as they came out, `tracker passes `found` ✓, …`.
    #[serde(default)]
    pub controls: String,
    /// Every declared control outcome came out as declared.
    #[serde(default)]
    pub controls_as_declared: bool,
    /// The learned memory's share of steps on states it had never seen.
    pub unseen: f64,
    /// Every comparison with its paired interval.
    pub difference: String,
    /// As expected.
    pub pass: bool,
    /// The learned memory's share of judged steps whose top-down term was paid.
    #[serde(default = "no_value")]
    pub top_down_learned: f64,
    /// The random policy's.
    #[serde(default = "no_value")]
    pub top_down_random: f64,
}

/// The value of a column an older `validation.csv` lacks.
fn no_value() -> f64 {
    f64::NAN
}

impl From<&Verdict> for VerdictRow {
    fn from(v: &Verdict) -> Self {
        let first = v.scenario.judge.first().map(|c| c.measure);
        let mean = |p: Policy, m: Option<Measure>| {
            m.and_then(|m| v.sample(p).and_then(|s| s.mean(m)))
                .map_or(f64::NAN, |i| i.mean)
        };
        let of = |p: Policy| mean(p, first);
        let top_down = |p: Policy| mean(p, Some(Measure::TopDown));
        Self {
            experiment: v.scenario.experiment.clone(),
            judged: v
                .scenario
                .judge
                .iter()
                .map(|c| format!("{} {}", c.measure.name(), c.threshold()))
                .collect::<Vec<_>>()
                .join("; "),
            learned: of(Policy::Learned),
            random: of(Policy::Random),
            still: of(Policy::Still),
            tracker: of(Policy::Tracker),
            averter: of(Policy::Averter),
            controls: controls_line(v, None),
            controls_as_declared: v.controls_as_declared(),
            unseen: v.learned.mean(Measure::Unseen).map_or(f64::NAN, |i| i.mean),
            difference: v
                .checks
                .iter()
                .filter(|c| !c.comparisons.is_empty())
                .map(|c| format!("{}: {}", c.criterion.measure.name(), comparisons(c)))
                .collect::<Vec<_>>()
                .join(" | "),
            pass: v.pass,
            top_down_learned: top_down(Policy::Learned),
            top_down_random: top_down(Policy::Random),
        }
    }
}

/// Where `marta validate <source>` writes its table, after locking the run folder
/// and checking that no table is there already (with `force`, an old one is moved to
/// `.old-<time>`): `<run>/validation.md`, or `<memory>.validation.md` beside a memory
/// file.
pub fn claim_table(
    source: &Path,
    force: bool,
) -> Result<(PathBuf, Option<crate::store::folder::FolderLock>)> {
    let (target, lock) = if source.is_dir() {
        (
            source.join("validation.md"),
            Some(crate::store::folder::lock(source)?),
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
        crate::store::folder::set_aside(&f)?;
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
    let bytes = w.into_inner().map_err(csv::IntoInnerError::into_error)?;
    Ok(write_atomic(&path.with_extension("csv"), &bytes)?)
}

/// Reads a `validation.csv`.
pub fn read_rows(path: &Path) -> Result<Vec<VerdictRow>> {
    let bad = |e| crate::store::AppError::bad_input_at(path.display().to_string(), e);
    let mut r = csv::Reader::from_path(path).map_err(bad)?;
    r.deserialize().map(|row| row.map_err(bad)).collect()
}

/// A validation as `marta validate`, `marta.validate` and a study's child ask for it.
#[derive(Debug, Clone, clap::Args, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidateRequest {
    /// A run folder (a curriculum's or a stage's) or a procedural-memory file.
    pub source: PathBuf,
    /// Which experiment: 1A … 3B, or all.
    #[arg(long, default_value = "all")]
    pub experiment: String,
    /// The scenario folder.
    #[arg(long, default_value = super::SCENARIOS)]
    pub scenarios: PathBuf,
    /// Override the episodes per experiment (100 in the paper).
    #[arg(long)]
    pub episodes: Option<u32>,
    /// Replace an existing validation.md (the old one is kept as `.old-<time>`).
    #[arg(long)]
    pub force: bool,
}

impl crate::hosting::child::Request for ValidateRequest {
    const KIND: &'static str = "validate";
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
