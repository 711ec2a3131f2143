//! The paper's claims, measured over seeds (`marta claims <run>…`): on the mean of the
//! last 20 episodes of each stage, with reuse each stage beats the one before, and
//! reuse beats training from scratch, in reward and in steps per episode. A claim
//! holds when the mean over seeds is ordered as claimed and the ordering holds in at
//! least 4 of every 5 seeds; fewer than 5 seeds cannot make a claim hold.

use crate::InputError;
use crate::metrics;
use crate::report::seed_runs;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Episodes at the end of a stage that a claim compares.
pub const LAST: usize = 20;
/// The fewest seeds that can make a claim hold.
pub const MIN_SEEDS: usize = 5;
/// The share of seeds whose ordering must agree (4 of 5).
pub const AGREEING_SHARE: f64 = 0.8;

/// What a claim compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measure {
    /// Mean reward per episode.
    Reward,
    /// Mean steps per episode.
    Steps,
}

/// One claim: the run folder expected to be greater, and the one it beats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Claim {
    /// Its number, 1–8.
    pub number: u8,
    /// The stage folder claimed greater.
    pub greater: &'static str,
    /// The stage folder claimed smaller.
    pub smaller: &'static str,
    /// Reward or steps.
    pub measure: Measure,
}

/// The eight claims, in the paper's order.
pub const CLAIMS: [Claim; 8] = {
    const fn c(
        number: u8,
        greater: &'static str,
        smaller: &'static str,
        measure: Measure,
    ) -> Claim {
        Claim {
            number,
            greater,
            smaller,
            measure,
        }
    }
    [
        c(1, "reuse-stage2", "stage1", Measure::Reward),
        c(2, "reuse-stage2", "stage1", Measure::Steps),
        c(3, "reuse-stage3", "reuse-stage2", Measure::Reward),
        c(4, "reuse-stage3", "reuse-stage2", Measure::Steps),
        c(5, "reuse-stage2", "scratch-stage2", Measure::Reward),
        c(6, "reuse-stage2", "scratch-stage2", Measure::Steps),
        c(7, "reuse-stage3", "scratch-stage3", Measure::Reward),
        c(8, "reuse-stage3", "scratch-stage3", Measure::Steps),
    ]
};

/// A claim measured over seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The claim.
    pub claim: Claim,
    /// Per seed: (greater side, smaller side), means of the last episodes.
    pub per_seed: Vec<(f64, f64)>,
    /// Whether it holds.
    pub holds: bool,
}

impl Outcome {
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
}

/// The seeds whose ordering must agree out of `seeds`.
pub fn needed(seeds: usize) -> usize {
    (AGREEING_SHARE * seeds as f64).ceil() as usize
}

/// Mean reward and steps of the last episodes of a stage folder.
fn last_means(stage_dir: &Path) -> Result<(f64, f64)> {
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
    Ok((
        last.iter().map(|r| f64::from(r.reward)).sum::<f64>() / n,
        last.iter().map(|r| f64::from(r.steps)).sum::<f64>() / n,
    ))
}

/// The curriculum folders of one seed each, from the arguments: a folder with
/// `seed-*` subfolders counts as all of them.
pub fn seed_folders(runs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut all = Vec::new();
    for r in runs {
        if !r.join("stage1").is_dir() && seed_runs(r) == [r.clone()] {
            return Err(InputError(format!(
                "{}: not a curriculum run (no stage1/)",
                r.display()
            ))
            .into());
        }
        all.extend(seed_runs(r));
    }
    Ok(all)
}

/// Measures every claim over `seeds` (curriculum folders, one per seed).
pub fn measure(seeds: &[PathBuf]) -> Result<Vec<Outcome>> {
    let mut outcomes = Vec::new();
    for claim in CLAIMS {
        let mut per_seed = Vec::new();
        for s in seeds {
            let pick = |(reward, steps): (f64, f64)| match claim.measure {
                Measure::Reward => reward,
                Measure::Steps => steps,
            };
            per_seed.push((
                pick(last_means(&s.join(claim.greater))?),
                pick(last_means(&s.join(claim.smaller))?),
            ));
        }
        let mut o = Outcome {
            claim,
            per_seed,
            holds: false,
        };
        let (a, b) = o.means();
        o.holds = seeds.len() >= MIN_SEEDS && a > b && o.agreeing() >= needed(seeds.len());
        outcomes.push(o);
    }
    Ok(outcomes)
}

/// The claims table, with each seed's pair of figures.
pub fn table(outcomes: &[Outcome]) -> String {
    let seeds = outcomes.first().map_or(0, |o| o.per_seed.len());
    let mut t = format!(
        "| # | claim | measure | mean | seeds ordered (need {}) | per seed | verdict |\n|---|---|---|---|---|---|---|\n",
        needed(seeds)
    );
    for o in outcomes {
        let (a, b) = o.means();
        let c = o.claim;
        let per: Vec<String> = o
            .per_seed
            .iter()
            .map(|(x, y)| format!("{x:.1} {} {y:.1}", if x > y { ">" } else { "≤" }))
            .collect();
        let verdict = if o.holds {
            "**holds**"
        } else if seeds < MIN_SEEDS {
            "fails (fewer than 5 seeds)"
        } else {
            "fails"
        };
        let _ = writeln!(
            t,
            "| {} | {} > {} | {:?} | {a:.1} vs {b:.1} | {}/{seeds} | {} | {verdict} |",
            c.number,
            c.greater,
            c.smaller,
            c.measure,
            o.agreeing(),
            per.join("; ")
        );
    }
    t
}

/// Measures the claims of `run` (one curriculum, or one per `seed-*` folder) and
/// writes them to `<run>/claims.md`; returns the table and whether all hold.
pub fn write(run: &Path) -> Result<(PathBuf, String, bool)> {
    let outcomes = measure(&seed_folders(&[run.to_path_buf()])?)?;
    let text = table(&outcomes);
    let path = run.join("claims.md");
    crate::viz::write_atomic(&path, format!("# The paper's claims\n\n{text}").as_bytes())?;
    Ok((path, text, outcomes.iter().all(|o| o.holds)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_of_five_seeds_is_the_share_of_any_seed_count() {
        assert_eq!(needed(5), 4);
        assert_eq!(needed(10), 8);
        assert_eq!(needed(6), 5);
        assert_eq!(needed(1), 1);
    }
}
