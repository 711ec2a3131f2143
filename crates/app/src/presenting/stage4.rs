//! Stage 4 (ours, not the paper's) on the results page, from a finished stage-4 study
//! (`configs/study-4.toml`): its learning table and figures, our claims (the ones that
//! name a stage-4 folder) over the default's seeds and the no-trace variant's, the
//! trace against no trace seed by seed, validation 4A and 4B, and the diagnostics of
//! the stage-4 folders. The section sits between two markers, so that it is
//! regenerated in place without the rest of the page.

use super::marked::Marks;
use crate::presenting::results;
use crate::running::claims::{self, Claim, Measure, Outcome, Verdict};
use crate::store::run::seed_runs;
use crate::store::{IoContext, Result, write_atomic};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The section's markers.
pub const MARKS: Marks = Marks {
    begin: "<!-- stage 4: generated, begin -->",
    end: "<!-- stage 4: generated, end -->",
};

/// The curriculum's last stage (stage 4) and its folders in its arms' order, as the
/// run's `curriculum.toml` declares them.
fn last_stage_folders(run: &Path) -> Result<(String, Vec<String>)> {
    let folders = crate::running::curriculum::CurriculumConfig::of_run(run)?.folders();
    let last = folders.last().map(|f| f.stage.clone()).unwrap_or_default();
    let dirs = folders
        .into_iter()
        .filter(|f| f.stage == last)
        .map(|f| f.dir)
        .collect();
    Ok((last, dirs))
}

/// Whether a claim compares one of `folders`.
fn names_one_of(o: &Outcome, folders: &[String]) -> bool {
    folders.contains(&o.claim.greater) || folders.contains(&o.claim.smaller)
}

/// The seed folders of a variant of the study.
fn variant(study: &Path, name: &str) -> Vec<PathBuf> {
    seed_runs(&study.join(name))
        .into_iter()
        .filter(|s| s.join("claims.md").exists())
        .collect()
}

/// The trace against no trace: per seed both variants ran, each stage-4 folder's
/// reward and reacquired share, as claims numbered after the curriculum's.
fn trace_against_none(
    with: &[PathBuf],
    without: &[PathBuf],
    arms: &[String],
    first: u8,
) -> Result<Vec<Outcome>> {
    let mut out = Vec::new();
    let mut number = first;
    for arm in arms {
        for measure in [Measure::Reward, Measure::Reacquired] {
            let mut per_seed = Vec::new();
            for w in with {
                let Some(o) = without.iter().find(|o| o.file_name() == w.file_name()) else {
                    continue;
                };
                per_seed.push((
                    claims::last_mean(&w.join(arm), measure)?,
                    claims::last_mean(&o.join(arm), measure)?,
                ));
            }
            let claim = Claim {
                number,
                greater: format!("{arm} (trace)"),
                smaller: format!("{arm} (no trace)"),
                measure,
            };
            out.push(Outcome::new(claim, per_seed));
            number += 1;
        }
    }
    Ok(out)
}

/// One plain sentence on whether the trace helps, arm by arm, from the comparisons
/// (two measures per arm, in `arms`' order).
fn does_the_trace_help(o: &[Outcome], arms: &[String]) -> String {
    let say = |o: &Outcome| {
        let what = o.claim.measure.name();
        match (o.verdict, o.difference) {
            (Verdict::Holds, _) => format!("it helps in {what}"),
            (_, Some(i)) if i.below_zero() => format!("it hurts in {what}"),
            _ => format!("the seeds cannot tell it from no trace in {what}"),
        }
    };
    let arms: Vec<String> = arms
        .iter()
        .zip(o.chunks(2))
        .map(|(arm, pair)| {
            let said: Vec<String> = pair.iter().map(say).collect();
            format!("in {arm}, {}", said.join(" and "))
        })
        .collect();
    format!(
        "Does the trace help? By the claims' rule over the seeds both variants ran: {}.\n",
        arms.join("; ")
    )
}

/// What a stage folder did over the last episodes of every seed.
struct Habits {
    /// Each reward part's label and mean per episode.
    parts: Vec<(String, f64)>,
    /// The share of episodes that ended on a joint limit.
    limits: f64,
    /// The three most taken actions, `a<id> <share>%`.
    top: String,
}

/// The habits of the folder `arm` over the last episodes of every seed of `runs`.
fn parts_of(runs: &[PathBuf], arm: &str) -> Result<Habits> {
    let rows = results::last_rows(runs, arm)?;
    let n = rows.len().max(1) as f64;
    let parts = marta_vocab::Part::ALL
        .into_iter()
        .filter(|p| p.term().paid_in(marta_vocab::Stage::Four))
        .map(|p| {
            let sum: f64 = rows.iter().map(|r| f64::from(r.terms[p])).sum();
            (p.label().to_string(), sum / n)
        })
        .collect();
    let limits = rows
        .iter()
        .filter(|r| r.end == marta_vocab::EpisodeEnd::JointLimit)
        .count();
    let mut counts = [0u64; crate::store::metrics::ACTIONS];
    for r in &rows {
        for (c, k) in counts.iter_mut().zip(r.actions.unwrap_or_default()) {
            *c += u64::from(k);
        }
    }
    Ok(Habits {
        parts,
        limits: limits as f64 / n,
        top: crate::running::validate::most_taken(&counts),
    })
}

/// Where reuse and scratch differ in stage 4, term by term: the measured side of
/// claims 9 and 10.
fn reuse_against_scratch(runs: &[PathBuf], arms: &[String]) -> Result<String> {
    let [reuse, scratch] = arms else {
        return Ok(String::new());
    };
    let (reuse, scratch) = (parts_of(runs, reuse)?, parts_of(runs, scratch)?);
    let terms: Vec<String> = reuse
        .parts
        .iter()
        .zip(&scratch.parts)
        .filter(|((_, a), (_, b))| (a - b).abs() >= 0.05)
        .map(|((label, a), (_, b))| format!("{label} {a:.1} against {b:.1}"))
        .collect();
    Ok(format!(
        "Where reuse and scratch differ in stage 4, per episode over the last {} of every seed: {}; {:.0}% of reuse's episodes ended on a joint limit, {:.0}% of scratch's; reuse's most taken actions {}, scratch's {}.\n",
        claims::LAST,
        terms.join(", "),
        100.0 * reuse.limits,
        100.0 * scratch.limits,
        reuse.top,
        scratch.top
    ))
}

/// Copies the variant's figures (drawn by `marta report`) beside the page.
fn figures(default: &Path, img: &Path) -> Result<()> {
    std::fs::create_dir_all(img).at("cannot create", img)?;
    crate::presenting::report::figures(
        default,
        marta_vocab::Stage::Four,
        crate::presenting::report::PANEL_STEP,
    )?;
    for name in ["results.png", "actions.png", "panel.png"] {
        let from = default.join("plots").join(name);
        let bytes = std::fs::read(&from).at("cannot read", &from)?;
        write_atomic(&img.join(format!("stage4-{name}")), &bytes)?;
    }
    Ok(())
}

/// The section (markers included) from the study in `study`; its figures go to `img`.
pub fn section(study: &Path, img: &Path) -> Result<String> {
    let with = variant(study, "default");
    let without = variant(study, "no-trace");
    let first = with.first().ok_or_else(|| {
        crate::store::InputError(format!(
            "{}: no finished seed of `default`",
            study.display()
        ))
    })?;
    figures(&study.join("default"), img)?;
    let mut s = format!(
        "{}\n## Beyond the paper: stage 4, the Pioneer behind a screen *(ours)*\n\n",
        MARKS.begin
    );
    let _ = writeln!(
        s,
        "Ours, not the paper's (the design, the rules and the claims: docs/cognition.md, \"Stage 4\", written before the study ran). Made by `marta study configs/study-4.toml` into {} ({} seeds of the default, {} of `no-trace`, the trace's two state bits left out), rendered with {}, validated by `marta validate {} --experiment 4A,4B` (100 episodes each), and written here by `marta report --stage4 {} --results <page>`.\n",
        study.display(),
        with.len(),
        without.len(),
        results::backend(first)?,
        first.display(),
        study.display()
    );
    s += "### Learning\n\n± is the standard deviation over seeds. Stages 1–3 are the paper's curriculum on the seeds of its study; rendered on this study's backend, their bits are those of that backend, not necessarily the paper study's. Stage 4 reuses the stage-3 memory (reuse) or starts empty (scratch).\n\n";
    s += &results::table(&with)?;
    s += "\n![reward and steps per episode, stages 1-4](img/stage4-results.png)\n\n![the share of each action and how episodes ended, stages 1-4](img/stage4-actions.png)\n\n![a step of stage 4 with the learned memory](img/stage4-panel.png)\n\n";
    let (stage, arms) = last_stage_folders(first)?;
    let ours = |o: &Outcome| names_one_of(o, &arms);
    let mine: Vec<Outcome> = claims::measure(&with)?.into_iter().filter(ours).collect();
    let _ = writeln!(s, "### Claims 9 and 10\n\n{}\n", claims::rule(with.len()));
    s += &claims::table(&mine);
    s.push('\n');
    s += &reuse_against_scratch(&with, &arms)?;
    let last = mine.last().map_or(10, |o| o.claim.number);
    let plain: Vec<Outcome> = claims::measure(&without)?
        .into_iter()
        .filter(ours)
        .collect();
    let _ = writeln!(
        s,
        "\nThe same claims in the no-trace variant ({} seeds):\n",
        without.len()
    );
    s += &claims::table(&plain);
    let compared = trace_against_none(&with, &without, &arms, last + 1)?;
    s += "\n### The trace against no trace\n\nEach stage-4 folder with the trace's bits in the state against the same folder without them, seed for seed (stages 1–3 are the same bits in both), by the claims' rule:\n\n";
    s += &claims::table(&compared);
    s.push('\n');
    s += &does_the_trace_help(&compared, &arms);
    let md = first.join("validation.md");
    let validation = std::fs::read_to_string(&md).at("cannot read", &md)?;
    let _ = writeln!(
        s,
        "\n### Validation: 4A and 4B\n\nOn {}:\n",
        first.display()
    );
    s += validation.trim_start_matches(|c| c != '|');
    s += "\n### Diagnostics of stage 4\n\n";
    let diagnostics = results::diagnostics(&with)?;
    let mut lines = diagnostics.lines();
    for line in lines.by_ref().take(2) {
        let _ = writeln!(s, "{line}");
    }
    let row_of_stage = format!("| {stage} |");
    for line in lines.filter(|l| l.contains(&row_of_stage)) {
        let _ = writeln!(s, "{line}");
    }
    s += "\n";
    s += MARKS.end;
    s += "\n";
    Ok(s)
}

/// Writes the section into `page` (its figures into the page's `img/`): in place of
/// the one there, or appended.
pub fn write_into(page: &Path, study: &Path) -> Result<()> {
    let img = page.parent().unwrap_or(Path::new(".")).join("img");
    MARKS.put(page, &section(study, &img)?)
}
