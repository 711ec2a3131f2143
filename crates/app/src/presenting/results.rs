//! The results page (`marta report <run> --results <page.md>`): generated from a
//! curriculum run's files, never typed by hand. Every number on it comes from the
//! run's `metrics.csv`, `validation.md` and plots.

use crate::running::curriculum::{CurriculumConfig, StageFolder};
use crate::store::metrics::{self, MetricsRow, mean_sd};
use crate::store::run::seed_runs;
use crate::store::write_atomic;
use crate::store::{IoContext, Result};
use marta_vocab::{EpisodeEnd, Part, Term};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Episodes at the end of a stage that the table averages: the claims'.
use crate::running::claims::LAST;

/// "12 joint-limit, 8 max-steps": how the episodes ended.
fn ends(rows: &[&MetricsRow]) -> String {
    EpisodeEnd::ALL
        .iter()
        .filter_map(|e| {
            let n = rows.iter().filter(|r| r.end == *e).count();
            (n > 0).then(|| format!("{n} {}", e.name()))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// One table row per arm and stage: mean ± sd over seeds of the last episodes' means.
pub(crate) fn table(runs: &[std::path::PathBuf]) -> Result<String> {
    let mut t = format!(
        "| arm | stage | mean reward, last {LAST} | mean steps, last {LAST} | how the last {LAST} ended (all seeds) |\n|---|---|---|---|---|\n"
    );
    for StageFolder { dir, arm, stage } in folders_of(runs)? {
        let dir = dir.as_str();
        let (mut reward, mut steps, mut all) = (Vec::new(), Vec::new(), Vec::new());
        for r in runs {
            let rows = metrics::read(&r.join(dir).join("metrics.csv"))?;
            let last: Vec<MetricsRow> = rows.iter().rev().take(LAST).cloned().collect();
            let n = last.len().max(1) as f64;
            reward.push(last.iter().map(|r| f64::from(r.reward)).sum::<f64>() / n);
            steps.push(last.iter().map(|r| f64::from(r.steps)).sum::<f64>() / n);
            all.extend(last);
        }
        let ((mr, sr), (ms, ss)) = (mean_sd(&reward), mean_sd(&steps));
        let refs: Vec<&MetricsRow> = all.iter().collect();
        writeln!(
            t,
            "| {arm} | {stage} | {mr:.1} ± {sr:.1} | {ms:.1} ± {ss:.1} | {} |",
            ends(&refs)
        )?;
    }
    Ok(t)
}

/// The stage folders of the first of `runs`, as its curriculum declares them.
fn folders_of(runs: &[PathBuf]) -> Result<Vec<StageFolder>> {
    Ok(match runs.first() {
        Some(r) => CurriculumConfig::of_run(r)?.folders(),
        None => Vec::new(),
    })
}

/// The last episodes of a stage folder over every seed.
pub(crate) fn last_rows(runs: &[PathBuf], dir: &str) -> Result<Vec<MetricsRow>> {
    let mut all = Vec::new();
    for r in runs {
        let rows = metrics::read(&r.join(dir).join("metrics.csv"))?;
        all.extend(rows.into_iter().rev().take(LAST));
    }
    Ok(all)
}

/// "62 pitch-high, 10 pitch-low": how often each key occurs in `rows`, most first.
pub(crate) fn tally(rows: &[MetricsRow], key: &dyn Fn(&MetricsRow) -> Option<String>) -> String {
    let mut c = std::collections::BTreeMap::<String, usize>::new();
    for k in rows.iter().filter_map(key) {
        *c.entry(k).or_default() += 1;
    }
    let mut v: Vec<(String, usize)> = c.into_iter().collect();
    v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    v.iter()
        .map(|(k, n)| format!("{n} {k}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The joint-limit endings of `rows` by joint and by last action.
fn limit_causes(rows: &[MetricsRow]) -> String {
    let joints = tally(rows, &|r| r.limit.map(|l| l.name().to_string()));
    if joints.is_empty() {
        return "none ended on a joint limit".into();
    }
    let actions = tally(rows, &|r| {
        r.limit.and(r.last_action).map(|a| format!("a{a}"))
    });
    format!("its joint-limit endings were {joints}, after the actions {actions}")
}

/// The share of the steps of `rows` whose top-down term was paid (it pays +1).
fn paid_share(rows: &[MetricsRow]) -> f64 {
    let steps: u64 = rows.iter().map(|r| u64::from(r.steps)).sum();
    let top_down = Part::of(Term::TopDown, None);
    let paid: f64 = rows.iter().map(|r| f64::from(r.terms[top_down])).sum();
    if steps == 0 { 0.0 } else { paid / steps as f64 }
}

/// The parts the stages of `rows` can pay (a run without stage 4 has no
/// reacquisition).
fn paid_parts(rows: &[Vec<MetricsRow>]) -> Vec<Part> {
    let last = rows.iter().flatten().map(|r| r.stage).max();
    let last = last.unwrap_or(marta_vocab::Stage::One);
    Part::ALL
        .into_iter()
        .filter(|p| p.term().paid_in(last))
        .collect()
}

/// The diagnostics' reward columns: each part's label, and after the top-down term's
/// the share of steps that it paid.
fn term_labels(parts: &[Part]) -> Vec<&'static str> {
    let mut labels = Vec::new();
    for &p in parts {
        labels.push(p.label());
        if p.term() == Term::TopDown {
            labels.push("top-down share");
        }
    }
    labels
}

/// Per stage folder, over the last episodes of every seed: how choices were made, the
/// reward by term, and for the episodes that ended on a joint limit, which joint and
/// which last action.
pub(crate) fn diagnostics(runs: &[PathBuf]) -> Result<String> {
    let folders = folders_of(runs)?;
    let all = folders
        .iter()
        .map(|f| last_rows(runs, &f.dir))
        .collect::<Result<Vec<_>>>()?;
    let parts = paid_parts(&all);
    let labels = ["arm", "stage", "explore", "exploit", "curious"]
        .into_iter()
        .chain(term_labels(&parts))
        .chain(["limit endings: joint", "limit endings: last action"])
        .collect::<Vec<_>>();
    let mut t = format!(
        "| {} |\n|{}\n",
        labels.join(" | "),
        "---|".repeat(labels.len())
    );
    for (StageFolder { arm, stage, .. }, rows) in folders.into_iter().zip(all) {
        let n = rows.len().max(1) as f64;
        let mean =
            |f: &dyn Fn(&MetricsRow) -> f32| rows.iter().map(|r| f64::from(f(r))).sum::<f64>() / n;
        let count = |key: &dyn Fn(&MetricsRow) -> Option<String>| tally(&rows, key);
        let mut terms = String::new();
        for &p in &parts {
            write!(terms, " {:.1} |", mean(&|r| r.terms[p]))?;
            if p.term() == Term::TopDown {
                write!(terms, " {:.3} |", paid_share(&rows))?;
            }
        }
        writeln!(
            t,
            "| {arm} | {stage} | {:.2} | {:.2} | {:.2} |{terms} {} | {} |",
            mean(&|r| r.explore),
            mean(&|r| r.exploit),
            mean(&|r| r.curious),
            count(&|r| r.limit.map(|l| l.name().to_string())),
            count(&|r| r.limit.and(r.last_action).map(|a| format!("a{a}"))),
        )?;
    }
    Ok(t)
}

/// The top-down share in validation (test mode) of the learned memory and of the
/// random policy, for each experiment where it was paid to either.
fn validation_top_down(run: &Path) -> Result<String> {
    let rows = crate::running::validate::read_rows(&run.join("validation.csv"))?;
    let shares: Vec<String> = rows
        .iter()
        .filter(|r| r.top_down_learned > 0.0 || r.top_down_random > 0.0)
        .map(|r| {
            format!(
                "{} learned memory {:.3}, random policy {:.3}",
                r.experiment, r.top_down_learned, r.top_down_random
            )
        })
        .collect();
    Ok(if shares.is_empty() {
        String::new()
    } else {
        format!(
            "\nThe top-down share in validation (test mode, the first seed, per experiment): {}.\n",
            shares.join("; ")
        )
    })
}

/// The line that names the claims that hold and those that fail (or, under the seeds
/// a verdict needs, the direction of each).
fn summary_line(outcomes: &[crate::running::claims::Outcome]) -> String {
    use crate::running::claims::{MIN_SEEDS, Verdict};
    let numbers = |f: &dyn Fn(&crate::running::claims::Outcome) -> bool| {
        let v: Vec<String> = outcomes
            .iter()
            .filter(|o| f(o))
            .map(|o| o.claim.number.to_string())
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    };
    let seeds = outcomes.first().map_or(0, |o| o.per_seed.len());
    if seeds < MIN_SEEDS {
        format!(
            "No verdict with {seeds} seed(s): a verdict needs {MIN_SEEDS} seeds. The direction agrees for claims {}; it disagrees for claims {}.\n\n",
            numbers(&|o| o.verdict == Verdict::NoVerdict { agrees: true }),
            numbers(&|o| o.verdict == Verdict::NoVerdict { agrees: false }),
        )
    } else {
        format!(
            "Claims that hold: {}. Claims that fail: {}.\n\n",
            numbers(&|o| o.holds()),
            numbers(&|o| !o.holds()),
        )
    }
}

/// What the claims found, in words; for each that fails (or, without a verdict, points
/// the other way), with how the compared episodes ended.
fn verdicts(runs: &[PathBuf], outcomes: &[crate::running::claims::Outcome]) -> Result<String> {
    use crate::running::claims::Verdict;
    let mut t = summary_line(outcomes);
    let seeds = outcomes.first().map_or(0, |o| o.per_seed.len());
    // The claims that fail, or without a verdict point the other way.
    let explained = |o: &&crate::running::claims::Outcome| {
        !o.holds() && o.verdict != Verdict::NoVerdict { agrees: true }
    };
    for o in outcomes.iter().filter(explained) {
        let (a, b) = o.means();
        let c = &o.claim;
        let greater = last_rows(runs, &c.greater)?;
        let smaller = last_rows(runs, &c.smaller)?;
        let found = o.verdict.in_words();
        writeln!(
            t,
            "- Claim {} ({} > {}, {:?}) {found}: {a:.1} against {b:.1}, a difference of {}, {} of {seeds} seeds ordered as claimed. The last {LAST} episodes of {} ended {} ({}); of {}, {}.",
            c.number,
            c.greater,
            c.smaller,
            c.measure,
            o.show_difference(),
            o.agreeing(),
            c.greater,
            ends(&greater.iter().collect::<Vec<_>>()),
            limit_causes(&greater),
            c.smaller,
            ends(&smaller.iter().collect::<Vec<_>>()),
        )?;
    }
    Ok(t)
}

/// The backend and adapter that made the run's first stage (its `backend.toml`); for
/// a run made before it was stored, what its config resolves to on this machine.
pub(crate) fn backend(run: &Path) -> Result<String> {
    let first = CurriculumConfig::of_run(run)?
        .first_dir()
        .unwrap_or_default();
    let stage1 = run.join(first);
    if let Some(id) = crate::store::run::stored_identity(&stage1)? {
        return Ok(id.to_string());
    }
    let cfg = crate::store::config::StageConfig::load(&stage1.join("config.toml"))?;
    let id = marta_sim::RenderIdentity::probe(&cfg.render)?;
    Ok(format!(
        "{id} (not stored with the run: what this machine picks)"
    ))
}

/// Writes the results page of `run` to `page`, copying the figures beside it into
/// `img/`; `command` is the command line that made the run.
pub fn write_page(
    run: &Path,
    page: &Path,
    command: &str,
    study: Option<&Path>,
    learners: Option<&str>,
) -> Result<()> {
    let runs = seed_runs(run);
    let dir = page.parent().unwrap_or(Path::new("."));
    let img = dir.join("img");
    std::fs::create_dir_all(&img).at("cannot create", &img)?;
    for name in ["results.png", "actions.png", "panel.png"] {
        let from = run.join("plots").join(name);
        let bytes = std::fs::read(&from).about(&from, || {
            format!("{}: run `marta report` first", from.display())
        })?;
        write_atomic(&img.join(name), &bytes)?;
    }
    let md = run.join("validation.md");
    let validation = std::fs::read_to_string(&md)
        .about(&md, || format!("{}: no validation.md", run.display()))?;
    let mut p = String::new();
    writeln!(p, "# Results\n")?;
    writeln!(
        p,
        "Generated by `marta report {} --results {}{}` from the run made by\n`{command}`. Do not edit it by hand: regenerate it.\n",
        run.display(),
        page.display(),
        study.map_or(String::new(), |s| format!(" --study {}", s.display()))
    )?;
    writeln!(
        p,
        "{} seed(s), {} as the run folder, rendered with {}. The bits of a run depend on the\nrenderer backend: Vulkan (lavapipe) and GL (llvmpipe) rasterise some edge pixels\ndifferently.\n",
        runs.len(),
        run.display(),
        backend(&runs[0])?
    )?;
    writeln!(p, "## Learning\n")?;
    writeln!(
        p,
        "± is the standard deviation over seeds (0 with one seed).\n"
    )?;
    p += &table(&runs)?;
    writeln!(p, "\n![reward and steps per episode](img/results.png)\n")?;
    writeln!(
        p,
        "Bold lines are a 10-episode moving average (with several seeds, their mean, and a band of ± one\nstandard deviation over seeds; with one, faint lines are the episodes); top: each stage reusing\nthe previous stage's memory, bottom: stages 2 and 3 from scratch.\n"
    )?;
    writeln!(
        p,
        "![the share of each action and how episodes ended, over training](img/actions.png)\n"
    )?;
    writeln!(
        p,
        "Per stage folder, all seeds together, in bins of episodes: left, the share of each action\ntaken (by id; grey keeps the head still, blues and greens move it, oranges move the fovea,\nreds follow attention, purples set a top-down emphasis); right, how the episodes ended.\n"
    )?;
    writeln!(
        p,
        "![a step of stage 3 with the learned memory](img/panel.png)\n"
    )?;
    writeln!(p, "## The paper's claims\n")?;
    let outcomes = crate::running::claims::measure(&runs)?;
    writeln!(p, "{}\n", crate::running::claims::rule(runs.len()))?;
    p += &crate::running::claims::table(&outcomes);
    writeln!(p)?;
    p += &verdicts(&runs, &outcomes)?;
    writeln!(p, "\n## Diagnostics\n")?;
    writeln!(
        p,
        "Means per episode over the last {LAST} episodes of every seed: the share of choices that explored,\nexploited or followed curiosity; the reward by term; the top-down share, the share of those\nepisodes' steps on which the top-down term was paid; and, for the episodes that ended on a\njoint limit, which joint and side, and which action came last.\n"
    )?;
    p += &diagnostics(&runs)?;
    p += &validation_top_down(run)?;
    writeln!(p, "\n## Validation\n")?;
    p += validation.trim_start_matches(|c| c != '|');
    if let Some(study) = study {
        p += &crate::presenting::study::results_section(study, &img)?;
    }
    if let Some(section) = learners {
        p = crate::presenting::learners::MARKS.splice(&p, section);
    }
    Ok(write_atomic(page, p.as_bytes())?)
}

#[cfg(test)]
mod tests {
    use super::{diagnostics, summary_line};
    use crate::running::claims::Outcome;
    use crate::running::curriculum::CurriculumConfig;
    use crate::store::metrics::{MetricsRow, MetricsWriter};
    use marta_runtime::EpisodeSummary;
    use marta_vocab::{EpisodeEnd, Part, Stage};

    #[test]
    fn the_diagnostics_table_has_a_column_per_part_as_before() {
        let run = std::env::temp_dir().join(format!("marta-results-{}", std::process::id()));
        std::fs::create_dir_all(run.join("stage1")).unwrap();
        let stage = "claims = []\n[[stages]]\nname = \"stage1\"\nfile = \"stage1.toml\"\n";
        std::fs::write(run.join("curriculum.toml"), stage).unwrap();
        let file = std::fs::File::create(run.join("stage1/metrics.csv")).unwrap();
        let mut w = MetricsWriter::new(file);
        w.write_header(Stage::One).unwrap();
        for (episode, bonus) in [(1, 0.5), (2, 1.5)] {
            let mut s = EpisodeSummary::new(episode);
            (s.steps, s.end) = (10, Some(EpisodeEnd::MaxSteps));
            for (p, v) in Part::ALL
                .into_iter()
                .zip([2.0, 3.0, 1.0, 5.0, 0.0, -10.0, bonus])
            {
                s.terms[p] = v;
            }
            w.write(&MetricsRow::new(Stage::One, &s, 4).unwrap())
                .unwrap();
        }
        drop(w);
        let table = diagnostics(std::slice::from_ref(&run)).unwrap();
        let _ = std::fs::remove_dir_all(&run);
        assert_eq!(
            table,
            "| arm | stage | explore | exploit | curious | new row | motor | virtual | top-down | top-down share | curiosity | penalty | bonus | limit endings: joint | limit endings: last action |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n\
             | both | stage1 | 0.00 | 0.00 | 0.00 | 2.0 | 3.0 | 1.0 | 5.0 | 0.500 | 0.0 | -10.0 | 1.0 |  |  |\n"
        );
    }

    #[test]
    fn the_summary_names_the_failing_claims_by_number_not_their_count() {
        let holds = vec![(2.0, 1.0); 5];
        let fails = vec![(1.0, 2.0); 5];
        let outcomes: Vec<Outcome> = CurriculumConfig::default()
            .claims()
            .into_iter()
            .map(|c| {
                let n = c.number;
                Outcome::new(c, if n <= 3 { holds.clone() } else { fails.clone() })
            })
            .collect();
        assert_eq!(
            summary_line(&outcomes),
            "Claims that hold: 1, 2, 3. Claims that fail: 4, 5, 6, 7, 8.\n\n"
        );
    }
}
