//! The study's page and figure: `study.md`'s table of claims and verdicts per variant,
//! `study.png`'s steps per episode, and the study's part of the results page.

use crate::presenting::report::{COLORS, Series, chart};
use crate::presenting::viz::register_font;
use crate::presenting::viz::write_png;
use crate::running::claims;
use crate::running::curriculum::{Arm, CurriculumConfig, StageFolder};
use crate::running::study::{Checked, StudyConfig, Variant, open, seed_dir};
use crate::running::validate::{VerdictRow, read_rows};
use crate::store::config::Override;
use crate::store::metrics::Curve;
use crate::store::write_atomic;
use crate::store::{IoContext, Result};
use plotters::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The claims of one variant over its seeds.
fn variant_claims(cfg: &StudyConfig, v: &Variant) -> Result<Vec<claims::Outcome>> {
    claims::measure(&cfg.seed_dirs(v))
}

/// The validation verdicts of one variant, per validated seed.
fn variant_verdicts(cfg: &StudyConfig, name: &str) -> Result<Vec<Vec<VerdictRow>>> {
    (0..u64::from(cfg.validation_seeds))
        .map(|k| read_rows(&seed_dir(&cfg.out, name, cfg.first_seed + k).join("validation.csv")))
        .collect()
}

/// One variant's line of the study table.
pub struct TableRow {
    /// The variant's name.
    pub variant: String,
    /// Its overrides, as `key=value` (none: the defaults).
    pub settings: Vec<String>,
    /// The eight claims over its seeds.
    pub claims: Vec<claims::Outcome>,
    /// Its validation verdicts, per validated seed.
    pub validation: Vec<Vec<VerdictRow>>,
}

/// The study table: each variant's claims and validation, as `study.md` shows them.
pub fn table(cfg: &StudyConfig, variants: &[Checked]) -> Result<Vec<TableRow>> {
    variants
        .iter()
        .map(|v| {
            let name = &v.variant.name;
            Ok(TableRow {
                variant: name.clone(),
                settings: v.overrides.iter().map(Override::to_arg).collect(),
                claims: variant_claims(cfg, &v.variant)?,
                validation: variant_verdicts(cfg, name)?,
            })
        })
        .collect()
}

/// The variants whose every curriculum and validation is done, and the names of the
/// others (a study stopped before its end).
pub fn finished(cfg: &StudyConfig, variants: &[Checked]) -> (Vec<Checked>, Vec<String>) {
    let done = |v: &Checked| {
        let dirs = cfg.seed_dirs(&v.variant);
        dirs.iter().all(|d| d.join("claims.md").exists())
            && dirs
                .iter()
                .take(cfg.validation_seeds as usize)
                .all(|d| d.join("validation.csv").exists())
    };
    let (yes, no): (Vec<&Checked>, Vec<&Checked>) = variants.iter().partition(|v| done(v));
    (
        yes.into_iter().cloned().collect(),
        no.into_iter().map(|v| v.variant.name.clone()).collect(),
    )
}

/// The line that names the variants a stopped study has not finished (none: empty).
fn not_run_line(not_run: &[String]) -> String {
    if not_run.is_empty() {
        return String::new();
    }
    let names: Vec<String> = not_run.iter().map(|n| format!("`{n}`")).collect();
    format!(
        "The study was stopped before these variants were finished, so they are not in the tables: {} (`marta study --resume` continues it).\n\n",
        names.join(", ")
    )
}

/// Writes `study.md` and `study.png` for the variants finished so far; returns the
/// page.
pub fn write(cfg: &StudyConfig, all: &[Checked], seconds: f64) -> Result<String> {
    let (done, not_run) = finished(cfg, all);
    let variants = &done[..];
    let mut s = format!("# Study: {}\n\n", seeds_line(cfg, variants));
    s += &not_run_line(&not_run);
    let more: Vec<String> = variants
        .iter()
        .map(|v| &v.variant)
        .filter(|v| cfg.validation_episodes_of(v) != cfg.validation_episodes)
        .map(|v| format!("{} for `{}`", cfg.validation_episodes_of(v), v.name))
        .collect();
    let more = if more.is_empty() {
        String::new()
    } else {
        format!(" ({})", more.join(", "))
    };
    let _ = writeln!(
        s,
        "{} Validation: {} episodes per experiment{more} on the first {} seed(s).\n",
        claims::rule(cfg.fewest_seeds() as usize),
        cfg.validation_episodes,
        cfg.validation_seeds
    );
    let rows = table(cfg, variants)?;
    let numbers: Vec<String> = rows
        .first()
        .map(|r| {
            r.claims
                .iter()
                .map(|o| o.claim.number.to_string())
                .collect()
        })
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "| variant | settings | claims held | {} | validation as expected |\n|---|---|---|{}---|",
        numbers.join(" | "),
        "---|".repeat(numbers.len())
    );
    let mut details = String::new();
    for (v, row) in variants.iter().zip(rows) {
        let TableRow {
            variant: name,
            settings,
            claims: outcomes,
            validation: verdicts,
        } = row;
        let held = outcomes.iter().filter(|o| o.holds()).count();
        let cells: Vec<String> = outcomes
            .iter()
            .map(|o| {
                let (a, b) = o.means();
                let mark = match o.verdict {
                    claims::Verdict::Holds => "✓",
                    claims::Verdict::Fails(_) => "✗",
                    claims::Verdict::NoVerdict { agrees: true } => "↑",
                    claims::Verdict::NoVerdict { agrees: false } => "↓",
                };
                format!("{mark} {a:.0}/{b:.0}")
            })
            .collect();
        let settings = if settings.is_empty() {
            "defaults".to_string()
        } else {
            settings
                .iter()
                .map(|o| format!("`{o}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let passed: Vec<String> = verdicts
            .iter()
            .map(|rows| {
                let ok: Vec<&str> = rows
                    .iter()
                    .filter(|r| r.pass)
                    .map(|r| r.experiment.as_str())
                    .collect();
                format!("{}/{} ({})", ok.len(), rows.len(), ok.join(" "))
            })
            .collect();
        let _ = writeln!(
            s,
            "| {name} | {settings} | {held}/8 | {} | {} |",
            cells.join(" | "),
            passed.join("; ")
        );
        let _ = writeln!(details, "\n## {name}\n\n{}\n", v.variant.about);
        details += &claims::table(&outcomes);
        for (k, rows) in verdicts.iter().enumerate() {
            let _ = writeln!(
                details,
                "\nValidation, seed {}:\n\n| exp | judged on | learned | random | still (reference) | tracker (control) | averter (control) | controls | unseen | difference [95%] | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|",
                cfg.first_seed + k as u64
            );
            for r in rows {
                let _ = writeln!(
                    details,
                    "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {:.3} | {} | {} |",
                    r.experiment,
                    r.judged,
                    r.learned,
                    r.random,
                    r.still,
                    r.tracker,
                    r.averter,
                    if r.controls.is_empty() {
                        "—"
                    } else {
                        &r.controls
                    },
                    r.unseen,
                    if r.difference.is_empty() {
                        "—"
                    } else {
                        &r.difference
                    },
                    if r.pass {
                        "as expected"
                    } else {
                        "not as expected"
                    }
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "\nEach claim cell: ✓ holds or ✗ fails (under {} seeds, no verdict: ↑ or ↓, whether the mean difference points the claimed way), then the two means compared (greater side / smaller side).",
        claims::MIN_SEEDS
    );
    s += &details;
    let _ = writeln!(s, "\nWall time of this invocation: {seconds:.0} s.");
    write_atomic(&cfg.out.join("study.md"), s.as_bytes())?;
    figure(cfg, variants)?;
    Ok(s)
}

/// The charts of `study.png`: each stage folder of the first variant's curriculum
/// with its pane, the shared stages and the reuse arm in the top row, each scratch
/// stage under its reuse twin.
fn panes(cfg: &StudyConfig, variants: &[Checked]) -> Result<Vec<(usize, StageFolder)>> {
    let Some(first) = variants
        .first()
        .and_then(|v| cfg.seed_dirs(&v.variant).into_iter().next())
    else {
        return Ok(Vec::new());
    };
    let folders = CurriculumConfig::of_run(&first)?.folders();
    let top: Vec<&StageFolder> = folders.iter().filter(|f| f.arm != Arm::Scratch).collect();
    let mut out: Vec<(usize, StageFolder)> = top
        .iter()
        .enumerate()
        .map(|(i, f)| (i, (*f).clone()))
        .collect();
    for f in folders.iter().filter(|f| f.arm == Arm::Scratch) {
        if let Some(i) = top.iter().position(|t| t.stage == f.stage) {
            out.push((top.len() + i, f.clone()));
        }
    }
    Ok(out)
}

/// Writes `study.png`: steps per episode of every variant (mean over seeds of the
/// moving average), one chart per stage folder.
pub fn figure(cfg: &StudyConfig, variants: &[Checked]) -> Result<PathBuf> {
    register_font();
    let (w, h) = (1800u32, 900u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let layout = panes(cfg, variants)?;
        let cols = layout.iter().filter(|(_, f)| f.arm != Arm::Scratch).count();
        let panes = root.split_evenly((2, cols.max(1)));
        for (pane, f) in &layout {
            let (pane, dir) = (*pane, f.dir.as_str());
            let mut series = Vec::new();
            for (i, v) in variants.iter().enumerate() {
                let seeds = cfg
                    .seed_dirs(&v.variant)
                    .iter()
                    .map(|d| Curve::read(&d.join(dir).join("metrics.csv")).map(|c| c.steps))
                    .collect::<Result<Vec<_>>>()?;
                series.push(Series {
                    label: v.variant.name.clone(),
                    color: COLORS[i % COLORS.len()],
                    seeds,
                });
            }
            chart(
                &panes[pane],
                &format!("Steps per episode, {dir}"),
                "steps",
                &series,
                false,
            )?;
        }
        root.present()?;
    }
    let path = cfg.out.join("study.png");
    write_png(&path, w, h, &buf, 1)?;
    Ok(path)
}

/// The study's part of the results page: its table, its figure (copied into `img`)
/// and the rule for defaults applied to it.
pub fn results_section(dir: &Path, img: &Path) -> Result<String> {
    let (cfg, all) = open(dir)?;
    let (variants, not_run) = finished(&cfg, &all);
    let md = dir.join("study.md");
    let page = std::fs::read_to_string(&md).about(&md, || {
        format!("{}: the study has not finished", dir.display())
    })?;
    let png = dir.join("study.png");
    let bytes = std::fs::read(&png).about(&png, || format!("{}: no study.png", dir.display()))?;
    write_atomic(&img.join("study.png"), &bytes)?;
    let table_end = page.find("\n## ").unwrap_or(page.len());
    let body = page[..table_end]
        .split_once('\n')
        .map_or("", |(_, rest)| rest)
        .trim();
    let mut s = format!("\n## The study: {}\n\n", seeds_line(&cfg, &variants));
    let _ = writeln!(
        s,
        "Made by `marta study` (`configs/study.toml`) into {}.\n",
        dir.display()
    );
    if !body.contains("The study was stopped before") {
        s += &not_run_line(&not_run);
    }
    s += body;
    s += "\n\n![steps per episode of every variant](img/study.png)\n\n";
    s += RULE_FOR_DEFAULTS;
    s += &defaults_in_use(&cfg, &variants)?;
    s += &against_the_defaults(&cfg, &variants)?;
    s += &unreproduced(&cfg, &variants)?;
    s += &crate::presenting::mechanics::section(&cfg, &variants)?;
    Ok(s)
}

/// A setting's value as the config files write it.
fn reading<T: Serialize>(v: &T) -> String {
    toml::Value::try_from(v)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}

/// How the defaults were chosen, for the results page.
const RULE_FOR_DEFAULTS: &str = "## The rule for defaults\n\nA default follows the paper's text where the text is explicit (`limits = end`, a small stage-1\nfield of view, no curiosity in stage 1, a reward for each new row, α, γ and the ε schedule). Where\nthe text admits several readings, the authors' public experiment code decides (curiosity through\nthe reward, counted over the episode; the motor reward on the winner after the move, at the edge\ntoward it; the attentional actions relative to the fovea; the no-salience end after more than 5\nsteps; the head reset to 0/0). Where both are silent the choice is ours (the top-down term paid\nwhen the winner's cell holds the goal, among others). No default was chosen by its results: every\nother reading is a variant above.\n";

/// What the study's default variant ran with: every reading, from its stage-3 file.
fn defaults_in_use(cfg: &StudyConfig, variants: &[Checked]) -> Result<String> {
    let Some(default) = variants.iter().find(|v| v.overrides.is_empty()) else {
        return Ok(String::new());
    };
    let run = seed_dir(&cfg.out, &default.variant.name, cfg.first_seed);
    let last = CurriculumConfig::of_run(&run)?
        .reuse_chain()
        .pop()
        .unwrap_or_default();
    let file = run.join(last).join("config.toml");
    let stage = crate::store::config::StageConfig::load(&file)?;
    let c = &stage.cognition;
    let readings = [
        ("curiosity_mode", reading(&c.curiosity_mode)),
        ("curiosity_scope", reading(&c.curiosity_scope)),
        ("motor_reward", reading(&c.motor_reward)),
        ("top_down_reward", reading(&c.top_down_reward)),
        ("attentional_actions", reading(&c.attentional_actions)),
        ("top_down_credit", reading(&c.top_down_credit)),
        ("goals", reading(&c.goals)),
        ("limits", reading(&c.limits)),
    ];
    let listed: Vec<String> = readings
        .iter()
        .map(|(k, v)| format!("`{k} = \"{v}\"`"))
        .collect();
    Ok(format!(
        "\nThe `{}` variant ran with {}, `top_down_gain = {}` and `start_pitch = {}`, the values of the stage files.\n",
        default.variant.name,
        listed.join(", "),
        stage.attention.top_down_gain,
        stage.world.marta.start_pitch
    ))
}

/// `12 variants: default over 20 seeds, the others over 5`.
fn seeds_line(cfg: &StudyConfig, variants: &[Checked]) -> String {
    let counts: Vec<String> = variants
        .iter()
        .map(|v| format!("{} over {}", v.variant.name, cfg.seeds_of(&v.variant)))
        .collect();
    let all_same = variants
        .iter()
        .all(|v| cfg.seeds_of(&v.variant) == cfg.seeds);
    if all_same {
        format!("{} variants × {} seeds", variants.len(), cfg.seeds)
    } else {
        format!("{} variants (seeds: {})", variants.len(), counts.join(", "))
    }
}

/// The numbers of the claims that hold over `dirs`.
fn holding(dirs: &[std::path::PathBuf]) -> Result<Vec<u8>> {
    Ok(claims::measure(dirs)?
        .iter()
        .filter(|o| o.holds())
        .map(|o| o.claim.number)
        .collect())
}

/// `1, 2, 3`, or `none`.
fn numbered(v: &[u8]) -> String {
    let v: Vec<String> = v.iter().map(u8::to_string).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// How many claims the defaults make hold, over all their seeds and over as many as
/// the other readings ran, against the readings that make more over those seeds.
fn against_the_defaults(cfg: &StudyConfig, variants: &[Checked]) -> Result<String> {
    let Some(default) = variants.iter().find(|v| v.overrides.is_empty()) else {
        return Ok(String::new());
    };
    let dirs = cfg.seed_dirs(&default.variant);
    let n = claims::measure(&dirs)?.len();
    let ours = holding(&dirs)?;
    let mut t = format!(
        "\nThe defaults make {} of {n} claims hold ({}), over {} seeds.",
        ours.len(),
        numbered(&ours),
        dirs.len()
    );
    // The same test as the other readings': the defaults over their first seeds.
    let few = (cfg.seeds as usize).min(dirs.len());
    let ours = if few < dirs.len() {
        let first = holding(&dirs[..few])?;
        t += &format!(
            " Over their first {few} seeds alone, as the other readings ran, they make {} hold ({}).",
            first.len(),
            numbered(&first)
        );
        first
    } else {
        ours
    };
    let mut more = Vec::new();
    for v in variants.iter().filter(|v| !v.overrides.is_empty()) {
        let theirs = holding(&cfg.seed_dirs(&v.variant))?;
        if theirs.len() > ours.len() {
            more.push((
                theirs.len(),
                format!(
                    "`{}` {} of {n} ({})",
                    v.variant.name,
                    theirs.len(),
                    numbered(&theirs)
                ),
            ));
        }
    }
    if more.is_empty() {
        t += " No other reading makes more hold.\n";
        return Ok(t);
    }
    more.sort_by(|a, b| b.0.cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
    let more: Vec<String> = more.into_iter().map(|(_, m)| m).collect();
    t += &format!(
        " Readings the rule does not pick that make more hold over their {few} seeds: {}. The faithful defaults reproduce fewer claims than those readings do.\n",
        more.join(", ")
    );
    Ok(t)
}

/// The claims that no variant makes hold.
fn unreproduced(cfg: &StudyConfig, variants: &[Checked]) -> Result<String> {
    let mut held: Vec<(u8, bool)> = Vec::new();
    for v in variants {
        for (i, o) in variant_claims(cfg, &v.variant)?.iter().enumerate() {
            if held.len() <= i {
                held.push((o.claim.number, false));
            }
            held[i].1 |= o.holds();
        }
    }
    let none: Vec<String> = held
        .iter()
        .filter(|(_, h)| !h)
        .map(|(n, _)| n.to_string())
        .collect();
    Ok(if none.is_empty() {
        "\nEvery claim holds under at least one reading.\n".into()
    } else {
        format!(
            "\nNo reading makes claims {} hold; the diagnostics above give the measured cause of each failure.\n",
            none.join(", ")
        )
    })
}
