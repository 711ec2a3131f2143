//! A curriculum's claims, measured over seeds (`marta claims <run>…`): each compares
//! the mean of the last 20 episodes of two stage folders, in reward or in steps per
//! episode, as the curriculum file declares (the paper's: with reuse each stage beats
//! the one before, and reuse beats training from scratch). A claim
//! holds when the mean over seeds is ordered as claimed, the ordering holds in at
//! least 4 of every 5 seeds, and, with 10 seeds or more, the 95% bootstrap interval of
//! the mean paired (per-seed) difference lies above zero. Fewer than 5 seeds give no
//! verdict, only whether the direction agrees.

use crate::running::curriculum::CurriculumConfig;
use crate::store::InputError;
use crate::store::Result;
use crate::store::bootstrap::{self, Interval};
use crate::store::metrics;
use crate::store::run::seed_runs;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Episodes at the end of a stage that a claim compares.
pub const LAST: usize = 20;
/// The fewest seeds that give a claim a verdict.
pub const MIN_SEEDS: usize = 5;
/// The fewest seeds from which a claim also needs its interval to exclude zero.
pub const INTERVAL_SEEDS: usize = 10;
/// The share of seeds whose ordering must agree (4 of 5).
pub const AGREEING_SHARE: f64 = 0.8;

/// What a claim compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measure {
    /// Mean reward per episode.
    Reward,
    /// Mean steps per episode.
    Steps,
    /// The share of the Pioneer's reappearances from behind a screen that the gaze
    /// cone held within the window (the reacquisition term over the reappearances,
    /// stage 4's files; a stage with none has 0).
    Reacquired,
}

impl Measure {
    /// Its name in a curriculum file.
    pub fn name(self) -> &'static str {
        match self {
            Measure::Reward => "reward",
            Measure::Steps => "steps",
            Measure::Reacquired => "reacquired",
        }
    }

    /// The decimals its figures are shown with (a share needs more than a count).
    pub fn digits(self) -> usize {
        match self {
            Measure::Reacquired => 3,
            Measure::Reward | Measure::Steps => 1,
        }
    }

    /// The measure named `name`.
    pub fn from_name(name: &str) -> Option<Measure> {
        [Measure::Reward, Measure::Steps, Measure::Reacquired]
            .into_iter()
            .find(|m| m.name() == name)
    }
}

/// A declared comparison, `greater > smaller: reward, steps`: one claim per measure.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Comparison {
    /// The stage folder claimed greater.
    pub greater: String,
    /// The stage folder claimed smaller.
    pub smaller: String,
    /// What it compares, a claim each.
    pub measures: Vec<Measure>,
}

impl TryFrom<String> for Comparison {
    type Error = String;
    fn try_from(text: String) -> std::result::Result<Self, String> {
        let bad = || format!("`{text}`: write `greater > smaller: reward, steps`");
        let (pair, measures) = text.split_once(':').ok_or_else(bad)?;
        let (greater, smaller) = pair.split_once('>').ok_or_else(bad)?;
        let measures = measures
            .split(',')
            .map(|m| {
                Measure::from_name(m.trim()).ok_or_else(|| {
                    format!(
                        "`{text}`: measure `{}`: use reward, steps or reacquired",
                        m.trim()
                    )
                })
            })
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let (greater, smaller) = (greater.trim().to_string(), smaller.trim().to_string());
        if greater.is_empty() || smaller.is_empty() {
            return Err(bad());
        }
        Ok(Self {
            greater,
            smaller,
            measures,
        })
    }
}

impl From<Comparison> for String {
    fn from(c: Comparison) -> String {
        let m: Vec<&str> = c.measures.iter().map(|m| m.name()).collect();
        format!("{} > {}: {}", c.greater, c.smaller, m.join(", "))
    }
}

/// One claim: the run folder expected to be greater, and the one it beats.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Claim {
    /// Its number, from 1 in the order declared.
    pub number: u8,
    /// The stage folder claimed greater.
    pub greater: String,
    /// The stage folder claimed smaller.
    pub smaller: String,
    /// Reward or steps.
    pub measure: Measure,
}

/// The claims of `comparisons`, one per measure, numbered from 1 in order.
pub fn number(comparisons: &[Comparison]) -> Vec<Claim> {
    comparisons
        .iter()
        .flat_map(|c| {
            c.measures
                .iter()
                .map(|&measure| (c.greater.clone(), c.smaller.clone(), measure))
        })
        .zip(1u8..)
        .map(|((greater, smaller, measure), number)| Claim {
            number,
            greater,
            smaller,
            measure,
        })
        .collect()
}

/// Why a claim measured over enough seeds does not hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// The means over seeds are not ordered as claimed.
    Reversed,
    /// Too few seeds are ordered as claimed.
    TooFewAgree,
    /// With 10 seeds or more: the interval of the mean difference reaches zero.
    IntervalReachesZero,
}

/// What the seeds say about a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// It holds.
    Holds,
    /// It fails, and why.
    Fails(Failure),
    /// Fewer than [`MIN_SEEDS`] seeds: no verdict; whether the mean difference points
    /// the claimed way.
    NoVerdict {
        /// The mean over seeds is ordered as claimed.
        agrees: bool,
    },
}

impl Verdict {
    /// The verdict as the claims table shows it.
    pub fn show(&self) -> String {
        match self {
            Verdict::Holds => "**holds**".into(),
            Verdict::Fails(_) => self.in_words(),
            Verdict::NoVerdict { agrees } => format!(
                "direction {}; a verdict needs {MIN_SEEDS} seeds",
                if *agrees { "agrees" } else { "disagrees" }
            ),
        }
    }

    /// The verdict in a sentence's words: "holds", "fails (why)" or "has no verdict
    /// (the direction agrees)".
    pub fn in_words(&self) -> String {
        match self {
            Verdict::Holds => "holds".into(),
            Verdict::Fails(f) => format!("fails ({})", f.why()),
            Verdict::NoVerdict { agrees } => format!(
                "has no verdict (the direction {})",
                if *agrees { "agrees" } else { "disagrees" }
            ),
        }
    }
}

impl Failure {
    /// Why, in a few words.
    pub fn why(&self) -> &'static str {
        match self {
            Failure::Reversed => "the means are not ordered as claimed",
            Failure::TooFewAgree => "too few seeds ordered as claimed",
            Failure::IntervalReachesZero => "the 95% interval of the difference reaches 0",
        }
    }
}

/// A claim measured over seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The claim.
    pub claim: Claim,
    /// Per seed: (greater side, smaller side), means of the last episodes.
    pub per_seed: Vec<(f64, f64)>,
    /// The mean paired difference (greater − smaller) with its 95% bootstrap interval
    /// over seeds, resampled from the claim's number; `None` without seeds.
    pub difference: Option<Interval>,
    /// What the seeds say.
    pub verdict: Verdict,
}

impl Outcome {
    /// Measures `claim` on its per-seed pairs of figures.
    pub fn new(claim: Claim, per_seed: Vec<(f64, f64)>) -> Self {
        let (greater, smaller): (Vec<f64>, Vec<f64>) = per_seed.iter().copied().unzip();
        let difference = bootstrap::paired(&greater, &smaller, u64::from(claim.number));
        let mut o = Outcome {
            claim,
            per_seed,
            difference,
            verdict: Verdict::Holds,
        };
        o.verdict = o.judge();
        o
    }

    /// The rule: ordered means, enough agreeing seeds, and from 10 seeds an interval
    /// above zero.
    fn judge(&self) -> Verdict {
        let seeds = self.per_seed.len();
        let (a, b) = self.means();
        if seeds < MIN_SEEDS {
            return Verdict::NoVerdict { agrees: a > b };
        }
        if a <= b {
            Verdict::Fails(Failure::Reversed)
        } else if self.agreeing() < needed(seeds) {
            Verdict::Fails(Failure::TooFewAgree)
        } else if seeds >= INTERVAL_SEEDS && !self.difference.is_some_and(|i| i.above_zero()) {
            Verdict::Fails(Failure::IntervalReachesZero)
        } else {
            Verdict::Holds
        }
    }

    /// Whether it holds.
    pub fn holds(&self) -> bool {
        self.verdict == Verdict::Holds
    }

    /// Mean over seeds of each side.
    pub fn means(&self) -> (f64, f64) {
        let n = self.per_seed.len().max(1) as f64;
        let (a, b) = self
            .per_seed
            .iter()
            .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
        (a / n, b / n)
    }

    /// Seeds ordered as claimed.
    pub fn agreeing(&self) -> usize {
        self.per_seed.iter().filter(|(a, b)| a > b).count()
    }

    /// The mean difference as the table shows it: with its interval from 5 seeds.
    pub fn show_difference(&self) -> String {
        let d = self.claim.measure.digits();
        match self.difference {
            None => "–".into(),
            Some(i) if self.per_seed.len() >= MIN_SEEDS => i.show(d),
            Some(i) => format!("{:+.d$} (no interval under {MIN_SEEDS} seeds)", i.mean),
        }
    }
}

/// The seeds whose ordering must agree out of `seeds`.
pub fn needed(seeds: usize) -> usize {
    (AGREEING_SHARE * seeds as f64).ceil() as usize
}

/// The rule, and what it asks of `seeds` seeds, in two sentences.
pub fn rule(seeds: usize) -> String {
    let general = format!(
        "A claim holds when the mean over seeds (of each seed's mean over the last {LAST} episodes) is ordered as claimed, at least 4 of every 5 seeds agree, and, from {INTERVAL_SEEDS} seeds, the 95% bootstrap interval of the mean paired difference over seeds lies above 0; fewer than {MIN_SEEDS} seeds give no verdict."
    );
    let here = if seeds < MIN_SEEDS {
        format!(
            "With {seeds} seed(s), each line says only whether the mean difference points the claimed way."
        )
    } else if seeds < INTERVAL_SEEDS {
        format!(
            "With {seeds} seeds, {} must agree; the interval is shown but not required.",
            needed(seeds)
        )
    } else {
        format!(
            "With {seeds} seeds, {} must agree and the interval must lie above 0.",
            needed(seeds)
        )
    };
    format!("{general} {here}")
}

/// A measure's mean over the last episodes of a stage folder.
pub fn last_mean(stage_dir: &Path, measure: Measure) -> Result<f64> {
    let rows = metrics::read(&stage_dir.join("metrics.csv"))?;
    if rows.is_empty() {
        return Err(InputError(format!(
            "{}: no episodes",
            stage_dir.join("metrics.csv").display()
        ))
        .into());
    }
    let last: Vec<_> = rows.iter().rev().take(LAST).collect();
    let n = last.len() as f64;
    let sum = |f: &dyn Fn(&metrics::MetricsRow) -> f64| last.iter().map(|r| f(r)).sum::<f64>();
    Ok(match measure {
        Measure::Reward => sum(&|r| f64::from(r.reward)) / n,
        Measure::Steps => sum(&|r| f64::from(r.steps)) / n,
        Measure::Reacquired => {
            let term = marta_vocab::Part::of(marta_vocab::Term::Reacquire, None);
            let reappeared = sum(&|r| f64::from(r.reappeared));
            let reacquired = sum(&|r| f64::from(r.terms[term]));
            if reappeared > 0.0 {
                reacquired / reappeared
            } else {
                0.0
            }
        }
    })
}

/// The curriculum folders of one seed each, from the arguments: a folder with
/// `seed-*` subfolders counts as all of them.
pub fn seed_folders(runs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut all = Vec::new();
    for r in runs {
        let seeds = seed_runs(r);
        if !seeds[0].join("curriculum.toml").is_file() {
            return Err(InputError(format!(
                "{}: not a curriculum run (no curriculum.toml)",
                r.display()
            ))
            .into());
        }
        all.extend(seeds);
    }
    Ok(all)
}

/// Measures every claim the first seed's curriculum declares over `seeds`
/// (curriculum folders, one per seed).
pub fn measure(seeds: &[PathBuf]) -> Result<Vec<Outcome>> {
    let Some(first) = seeds.first() else {
        return Ok(Vec::new());
    };
    let mut outcomes = Vec::new();
    for claim in CurriculumConfig::of_run(first)?.claims() {
        let mut per_seed = Vec::new();
        for s in seeds {
            per_seed.push((
                last_mean(&s.join(&claim.greater), claim.measure)?,
                last_mean(&s.join(&claim.smaller), claim.measure)?,
            ));
        }
        outcomes.push(Outcome::new(claim, per_seed));
    }
    Ok(outcomes)
}

/// The claims table: the means, the mean difference with its interval, each seed's
/// pair of figures and the verdict.
pub fn table(outcomes: &[Outcome]) -> String {
    let seeds = outcomes.first().map_or(0, |o| o.per_seed.len());
    let mut t = format!(
        "| # | claim | measure | mean | difference, 95% interval | seeds ordered (need {}) | per seed | verdict |\n|---|---|---|---|---|---|---|---|\n",
        needed(seeds)
    );
    for o in outcomes {
        let (a, b) = o.means();
        let c = &o.claim;
        let d = c.measure.digits();
        let per: Vec<String> = o
            .per_seed
            .iter()
            .map(|(x, y)| format!("{x:.d$} {} {y:.d$}", if x > y { ">" } else { "≤" }))
            .collect();
        let _ = writeln!(
            t,
            "| {} | {} > {} | {:?} | {a:.d$} vs {b:.d$} | {} | {}/{seeds} | {} | {} |",
            c.number,
            c.greater,
            c.smaller,
            c.measure,
            o.show_difference(),
            o.agreeing(),
            per.join("; "),
            o.verdict.show()
        );
    }
    t
}

/// The rule over the table, as `marta claims` and `claims.md` show them.
pub fn page(outcomes: &[Outcome]) -> String {
    let seeds = outcomes.first().map_or(0, |o| o.per_seed.len());
    format!("{}\n\n{}", rule(seeds), table(outcomes))
}

/// Measures the claims of `run` (one curriculum, or one per `seed-*` folder) and
/// writes them to `<run>/claims.md`; returns the page and whether all hold.
pub fn write(run: &Path) -> Result<(PathBuf, String, bool)> {
    let outcomes = measure(&seed_folders(&[run.to_path_buf()])?)?;
    let text = page(&outcomes);
    let path = run.join("claims.md");
    crate::store::write_atomic(&path, format!("# Claims\n\n{text}").as_bytes())?;
    Ok((path, text, outcomes.iter().all(Outcome::holds)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's claims, as the default curriculum declares them.
    fn paper(k: usize) -> Claim {
        CurriculumConfig::default().claims().swap_remove(k)
    }

    #[test]
    fn four_of_five_seeds_is_the_share_of_any_seed_count() {
        assert_eq!(needed(5), 4);
        assert_eq!(needed(10), 8);
        assert_eq!(needed(6), 5);
        assert_eq!(needed(1), 1);
    }

    /// Ten seeds, eight ordered as claimed by `win`, two against by `lose`.
    fn ten(win: f64, lose: f64) -> Outcome {
        let per_seed = (0..10)
            .map(|k| {
                if k < 8 {
                    (100.0 + win, 100.0)
                } else {
                    (100.0, 100.0 + lose)
                }
            })
            .collect();
        Outcome::new(paper(0), per_seed)
    }

    #[test]
    fn from_ten_seeds_the_interval_must_exclude_zero() {
        // 8/10 agree and the mean is ordered either way; only the interval differs.
        let wide = ten(1.0, 3.0);
        assert!(wide.means().0 > wide.means().1);
        assert_eq!(wide.agreeing(), 8);
        assert_eq!(
            wide.verdict,
            Verdict::Fails(Failure::IntervalReachesZero),
            "{wide:?}"
        );
        let narrow = ten(10.0, 1.0);
        assert!(narrow.difference.unwrap().above_zero(), "{narrow:?}");
        assert_eq!(narrow.verdict, Verdict::Holds, "{narrow:?}");
        // The same figures over 5 seeds need no interval.
        let five = Outcome::new(paper(0), wide.per_seed[4..9].to_vec());
        assert_eq!(five.agreeing(), 4);
        assert_eq!(five.verdict, Verdict::Holds, "{five:?}");
    }

    #[test]
    fn under_five_seeds_there_is_a_direction_and_no_verdict() {
        let one = Outcome::new(paper(1), vec![(3.0, 1.0)]);
        assert_eq!(one.verdict, Verdict::NoVerdict { agrees: true });
        assert!(!one.holds());
        let text = one.verdict.show();
        assert!(
            !text.contains("fail") && text.contains("needs 5 seeds"),
            "{text}"
        );
        let against = Outcome::new(paper(1), vec![(1.0, 3.0); 4]);
        assert_eq!(against.verdict, Verdict::NoVerdict { agrees: false });
        assert!(one.show_difference().starts_with("+2.0"));
        assert!(rule(1).contains("no verdict") && !rule(1).contains("fail"));
    }

    #[test]
    fn a_declared_comparison_is_one_claim_per_measure_numbered_in_order() {
        let claims = CurriculumConfig::default().claims();
        assert_eq!(claims.len(), 8);
        let c = &claims[4];
        assert_eq!(
            (c.number, c.greater.as_str(), c.smaller.as_str(), c.measure),
            (5, "reuse-stage2", "scratch-stage2", Measure::Reward)
        );
        assert_eq!(claims[7].measure, Measure::Steps);
        let back = Comparison::try_from("a > b: steps".to_string()).unwrap();
        assert_eq!(String::from(back), "a > b: steps");
        let bad = Comparison::try_from("a > b: speed".to_string()).unwrap_err();
        assert!(bad.contains("speed"), "{bad}");
        assert!(Comparison::try_from("a, b".to_string()).is_err());
    }

    #[test]
    fn the_interval_is_seeded_by_the_claim() {
        let per_seed: Vec<(f64, f64)> = (0..7).map(|k| (k as f64 * 3.0, 5.0)).collect();
        let a = Outcome::new(paper(2), per_seed.clone());
        assert_eq!(a, Outcome::new(paper(2), per_seed));
        assert!(a.show_difference().contains('['), "{}", a.show_difference());
    }
}
