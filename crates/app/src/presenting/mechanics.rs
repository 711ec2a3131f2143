//! The results page's comparison of the faithful defaults with the authors' mechanics
//! (a study variant that takes a profile): claims, validation and how the episodes of
//! each stage ended, side by side, and what the profile does not reproduce.

use crate::presenting::results::{last_rows, tally};
use crate::running::claims;
use crate::running::curriculum::CurriculumConfig;
use crate::running::study::{Checked, StudyConfig, seed_dir};
use crate::running::validate::read_rows;
use crate::store::Result;
use std::fmt::Write as _;

/// The section, or nothing when the study has no default or no profile variant.
pub fn section(cfg: &StudyConfig, variants: &[Checked]) -> Result<String> {
    let default = variants.iter().find(|v| v.overrides.is_empty());
    let profiles = variants.iter().filter(|v| v.variant.profile.is_some());
    let Some(default) = default else {
        return Ok(String::new());
    };
    let mut s = String::new();
    for p in profiles {
        s += &format!(
            "\n## The faithful defaults and the authors' mechanics (`{}`)\n\n",
            p.variant.name
        );
        s += "| | seeds | claims that hold | validation as expected (first seed) | controls as declared |\n|---|---|---|---|---|\n";
        for v in [default, p] {
            s += &row(cfg, v)?;
        }
        s += "\nHow the last 20 episodes of each stage ended, over every seed:\n\n| stage folder | defaults | authors' mechanics |\n|---|---|---|\n";
        let first = cfg.seed_dirs(&default.variant).into_iter().next();
        let folders = match first {
            Some(d) => CurriculumConfig::of_run(&d)?.folders(),
            None => Vec::new(),
        };
        for dir in folders.iter().map(|f| f.dir.as_str()) {
            let _ = writeln!(
                s,
                "| {dir} | {} | {} |",
                endings(cfg, default, dir)?,
                endings(cfg, p, dir)?
            );
        }
        s += NOT_REPRODUCED;
    }
    Ok(s)
}

/// What the profile leaves as the paper's text, and why.
const NOT_REPRODUCED: &str = "\nThe profile does not reproduce one of the code's mechanics: the code updated its Q-table once, at\nthe end of an episode, with the episode's summed reward, a Monte-Carlo update of every visited\npair by one return. The paper's text describes per-step Q-learning, and that is a different\nlearner, not a different task, so the profile keeps the learner of the text and changes only the\ntask. Its fall is stated on the head's pitch (past 0.6 rad), since Marta's camera sits so close to\nthe pitch axis that its forward travel, the code's measure, peaks at 0.46 rad (docs/cognition.md).\n";

/// One variant's line: its claims over its seeds, its first seed's validation.
fn row(cfg: &StudyConfig, v: &Checked) -> Result<String> {
    let dirs = cfg.seed_dirs(&v.variant);
    let outcomes = claims::measure(&dirs)?;
    let held: Vec<String> = outcomes
        .iter()
        .filter(|o| o.holds())
        .map(|o| o.claim.number.to_string())
        .collect();
    let csv = seed_dir(&cfg.out, &v.variant.name, cfg.first_seed).join("validation.csv");
    let rows = read_rows(&csv)?;
    let pass: Vec<&str> = rows
        .iter()
        .filter(|r| r.pass)
        .map(|r| r.experiment.as_str())
        .collect();
    let declared = rows.iter().filter(|r| r.controls_as_declared).count();
    Ok(format!(
        "| `{}` | {} | {} of {} ({}) | {} of {} ({}) | {} of {} |\n",
        v.variant.name,
        dirs.len(),
        held.len(),
        outcomes.len(),
        if held.is_empty() {
            "none".into()
        } else {
            held.join(", ")
        },
        pass.len(),
        rows.len(),
        if pass.is_empty() {
            "none".into()
        } else {
            pass.join(", ")
        },
        declared,
        rows.len(),
    ))
}

/// "312 max-steps, 88 joint-limit": how the last episodes of `dir` ended, most first.
fn endings(cfg: &StudyConfig, v: &Checked, dir: &str) -> Result<String> {
    let last = last_rows(&cfg.seed_dirs(&v.variant), dir)?;
    Ok(tally(&last, &|r| Some(r.end.name().to_string())))
}
