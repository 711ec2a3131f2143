//! The two learners side by side on the results page: the paper's Q-table and the
//! network learner, from a finished study whose variants differ only in
//! `cognition.learner` (`configs/learners.toml`). For each: the claims that hold,
//! the validation verdicts, how often a step meets a state never seen before, and
//! the wall time of a curriculum. The section sits between two markers, so that it
//! is regenerated in place without the rest of the page.

use crate::running::claims;
use crate::running::study::{Checked, StudyConfig, open, seed_dir};
use crate::running::validate::read_rows;
use crate::store::metrics::{self, MetricsRow};
use crate::store::{AppError, InputError, IoContext, Result};
use std::fmt::Write as _;
use std::path::Path;

/// The line before the section.
pub const BEGIN: &str = "<!-- the two learners: generated, begin -->";
/// The line after it.
pub const END: &str = "<!-- the two learners: generated, end -->";

/// One learner's figures over its seeds.
struct Figures {
    held: Vec<u8>,
    validation: String,
    unseen: f64,
    new_states: Vec<(String, f64)>,
    /// How many claims the curriculum declares.
    claims: usize,
    wall: f64,
}

/// The share of steps that met a new state over the last tenth of a stage's episodes,
/// averaged over `dirs` (the reuse arm's stage folders).
fn new_state_share(dirs: &[std::path::PathBuf], stage: &str) -> Result<f64> {
    let mut shares = Vec::with_capacity(dirs.len());
    for d in dirs {
        let rows = metrics::read(&d.join(stage).join("metrics.csv"))?;
        let tail: &[MetricsRow] = &rows[rows.len() - rows.len().div_ceil(10)..];
        let steps: u32 = tail.iter().map(|r| r.steps).sum();
        let new: u32 = tail.iter().map(|r| r.new_rows).sum();
        shares.push(f64::from(new) / f64::from(steps.max(1)));
    }
    Ok(shares.iter().sum::<f64>() / shares.len().max(1) as f64)
}

/// A curriculum's total wall time, from its `summary.md`.
fn wall_time(dir: &Path) -> Result<f64> {
    let path = dir.join("summary.md");
    let text = std::fs::read_to_string(&path).at("cannot read", &path)?;
    text.split("Total wall time: ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .ok_or_else(|| {
            AppError::from(InputError(format!(
                "{}: no total wall time",
                path.display()
            )))
        })
}

/// One variant's figures.
fn figures(cfg: &StudyConfig, v: &Checked) -> Result<Figures> {
    let dirs = cfg.seed_dirs(&v.variant);
    let outcomes = claims::measure(&dirs)?;
    let held = outcomes
        .iter()
        .filter(|o| o.holds())
        .map(|o| o.claim.number)
        .collect();
    let first = seed_dir(&cfg.out, &v.variant.name, cfg.first_seed);
    let rows = read_rows(&first.join("validation.csv"))?;
    let ok: Vec<&str> = rows
        .iter()
        .filter(|r| r.pass)
        .map(|r| r.experiment.as_str())
        .collect();
    let unseen = rows.iter().map(|r| r.unseen).sum::<f64>() / rows.len().max(1) as f64;
    let mut new_states = Vec::new();
    for dir in crate::running::curriculum::CurriculumConfig::of_run(&first)?.reuse_chain() {
        let share = new_state_share(&dirs, &dir)?;
        new_states.push((dir, share));
    }
    let mut walls = dirs
        .iter()
        .map(|d| wall_time(d))
        .collect::<Result<Vec<_>>>()?;
    Ok(Figures {
        held,
        validation: format!("{}/{} ({})", ok.len(), rows.len(), ok.join(" ")),
        unseen,
        new_states,
        claims: outcomes.len(),
        wall: crate::running::bench::median(&mut walls),
    })
}

/// `1, 2, 3`, or `none`.
fn numbered(v: &[u8]) -> String {
    if v.is_empty() {
        return "none".into();
    }
    v.iter().map(u8::to_string).collect::<Vec<_>>().join(", ")
}

/// The section, markers included, for the learners study in `dir`.
pub fn section(dir: &Path) -> Result<String> {
    let (cfg, variants) = open(dir)?;
    let mut s = format!("{BEGIN}\n## The two learners: the Q-table and the network\n\n");
    let finished = std::fs::metadata(dir.join("study.md"))
        .and_then(|m| m.modified())
        .map_or_else(|_| "an unknown date".into(), crate::store::folder::utc_date);
    let _ = writeln!(
        s,
        "Made by `marta study configs/learners.toml` into {} (finished on {finished}), and written here by `marta report --learners {} --results <page>`. Both learners ran the same curriculum over the same {} seeds ({}–{}); the variants differ only in `cognition.learner`. Validation: {} episodes per experiment on seed {}. \"Unseen\" is the share of validation steps on a state the memory never met in training; \"new states\" is the share of training steps that met a state for the first time over the last tenth of each stage (reuse arm).\n",
        dir.display(),
        dir.display(),
        cfg.seeds,
        cfg.first_seed,
        cfg.first_seed + u64::from(cfg.seeds) - 1,
        cfg.validation_episodes,
        cfg.first_seed,
    );
    let all: Vec<Figures> = variants
        .iter()
        .map(|v| figures(&cfg, v))
        .collect::<Result<_>>()?;
    let stages: Vec<&str> = all
        .first()
        .map(|f| f.new_states.iter().map(|(d, _)| d.as_str()).collect())
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "| learner | claims that hold | validation as expected | unseen in validation | new states, {} | wall time per curriculum (median) |\n|---|---|---|---|---|---|",
        stages.join(" / ")
    );
    for (v, f) in variants.iter().zip(&all) {
        let shares: Vec<String> = f
            .new_states
            .iter()
            .map(|(_, x)| format!("{x:.4}"))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} of {} ({}) | {} | {:.3} | {} | {:.0} s |",
            v.variant.name,
            f.held.len(),
            f.claims,
            numbered(&f.held),
            f.validation,
            f.unseen,
            shares.join(" / "),
            f.wall
        );
    }
    if let Some(v) = variants.first() {
        let summary = dir
            .join(&v.variant.name)
            .join(format!("seed-{}", cfg.first_seed))
            .join("summary.md");
        let text = std::fs::read_to_string(&summary).unwrap_or_default();
        if let Some(line) = text.lines().find(|l| l.starts_with("Rendered with")) {
            let _ = writeln!(s, "\n{line}");
        }
    }
    s += "\nThe network generalises: a state it never met still gets the Q-values its inputs give, where the table acts on a fresh random row. The wall times were measured with the study's curricula sharing the machine's cores.\n";
    s += END;
    s += "\n";
    Ok(s)
}

/// Writes the section into `page`: in place of the one there, or appended.
pub fn write_into(page: &Path, dir: &Path) -> Result<()> {
    MARKS.put(page, &section(dir)?)
}

/// The section's markers.
pub const MARKS: super::marked::Marks = super::marked::Marks {
    begin: BEGIN,
    end: END,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_page_gives_back_its_section_markers_included() {
        let section = format!("{BEGIN}\nthe table\n{END}");
        let page = format!("# Page\n\n{section}\n## After\n");
        assert_eq!(MARKS.section_of(&page), Some(section.as_str()));
        assert_eq!(MARKS.section_of("# Page\n"), None);
        assert_eq!(MARKS.splice(&page, &format!("{section}\n")), page);
    }

    #[test]
    fn the_section_replaces_its_old_self_and_nothing_else() {
        let first = MARKS.splice("# Page\n\ntext\n", &format!("{BEGIN}\nold\n{END}\n"));
        assert_eq!(first, format!("# Page\n\ntext\n\n{BEGIN}\nold\n{END}\n"));
        let page = format!("{first}## After\n");
        let again = MARKS.splice(&page, &format!("{BEGIN}\nnew\n{END}\n"));
        assert_eq!(
            again,
            format!("# Page\n\ntext\n\n{BEGIN}\nnew\n{END}\n## After\n")
        );
    }
}
