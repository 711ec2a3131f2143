//! `marta report <run>`: the paper's results figure (reward and steps per episode for
//! each stage, reuse against scratch, with a moving average), the actions figure (per
//! stage, the share of each action and how episodes ended, over training) and a
//! paper-style panel of one step (camera view, salience map with the winner, top-down
//! view), each pane titled.

use crate::InputError;
use crate::config::StageConfig;
use crate::viz;
use anyhow::{Context, Result};
use marta_cognition::Mode;
use marta_cognition::memory::ProceduralMemory;
use marta_runtime::messages::{Frame, Message, Salience, salience_flags};
use marta_sim::math::{Pose, Rot3, Vec3};
use marta_sim::world::pioneer_half_extents;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Episodes of the moving average.
pub const WINDOW: usize = 10;

/// One stage's per-episode reward and steps.
#[derive(Debug, Clone)]
pub struct Curve {
    /// The stage (none for an empty file).
    pub stage: Option<marta_vocab::Stage>,
    /// Reward per episode.
    pub reward: Vec<f64>,
    /// Steps per episode.
    pub steps: Vec<f64>,
}

impl Curve {
    /// Reads a stage's `metrics.csv`.
    pub fn read(path: &Path) -> Result<Curve> {
        let rows = crate::metrics::read(path)?;
        Ok(Curve {
            stage: rows.first().map(|r| r.stage),
            reward: rows.iter().map(|r| f64::from(r.reward)).collect(),
            steps: rows.iter().map(|r| f64::from(r.steps)).collect(),
        })
    }
}

/// The moving average over `w` episodes (shorter at the start).
pub fn moving_average(v: &[f64], w: usize) -> Vec<f64> {
    (0..v.len())
        .map(|i| {
            let lo = (i + 1).saturating_sub(w);
            v[lo..=i].iter().sum::<f64>() / (i + 1 - lo) as f64
        })
        .collect()
}

/// Makes the sans-serif font available to the charts.
pub fn register_font() {
    let _ = plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        epaint_default_fonts::UBUNTU_LIGHT,
    );
}

/// One line of a chart: a value per episode for each seed.
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// Its colour.
    pub color: RGBColor,
    /// Per seed, the value per episode.
    pub seeds: Vec<Vec<f64>>,
}

/// Colours for series, in order (matplotlib's tab10).
pub const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The series of a stage's curves, coloured by stage.
fn stage_series(curves: &[(Option<marta_vocab::Stage>, Vec<Vec<f64>>)]) -> Vec<Series> {
    curves
        .iter()
        .map(|(stage, seeds)| Series {
            label: stage.map_or("no episodes".into(), |s| format!("stage {s}")),
            color: COLORS[stage.map_or(0, |s| usize::from(s.number()) - 1)],
            seeds: seeds.clone(),
        })
        .collect()
}

/// One chart of series. With one seed: the raw values (faint) and their moving
/// average; with several: the mean over seeds of the moving averages and, when `band`,
/// a band of ± one standard deviation.
pub fn chart(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    y_label: &str,
    series: &[Series],
    band: bool,
) -> Result<()> {
    let n = series
        .iter()
        .flat_map(|s| s.seeds.iter().map(Vec::len))
        .max()
        .unwrap_or(1)
        .max(2);
    let ymax = series
        .iter()
        .flat_map(|s| s.seeds.iter().flatten().copied())
        .fold(1.0f64, f64::max)
        * 1.05;
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(48)
        // Episodes are whole numbers: an integer axis, so its ticks are too.
        .build_cartesian_2d(1u32..n as u32, 0f64..ymax)?;
    // Rewards and steps run to hundreds: whole numbers read faster there.
    let whole = |y: &f64| format!("{y:.0}");
    let decimal = |y: &f64| format!("{y:.1}");
    c.configure_mesh()
        .x_desc("episode")
        .y_desc(y_label)
        .y_label_formatter(if ymax >= 20.0 { &whole } else { &decimal })
        .label_style(("sans-serif", 13))
        .draw()?;
    for Series {
        label,
        color,
        seeds,
    } in series
    {
        let color = *color;
        let averaged: Vec<Vec<f64>> = seeds.iter().map(|v| moving_average(v, WINDOW)).collect();
        let len = averaged.iter().map(Vec::len).min().unwrap_or(0);
        let xs = |i: usize| i as u32 + 1;
        let (mean, sd): (Vec<f64>, Vec<f64>) = (0..len)
            .map(|i| crate::metrics::mean_sd(&averaged.iter().map(|a| a[i]).collect::<Vec<_>>()))
            .unzip();
        if seeds.len() == 1 && band {
            c.draw_series(LineSeries::new(
                seeds[0].iter().enumerate().map(|(i, y)| (xs(i), *y)),
                color.mix(0.25),
            ))?;
        } else if band {
            let mut band: Vec<(u32, f64)> = (0..len).map(|i| (xs(i), mean[i] + sd[i])).collect();
            band.extend((0..len).rev().map(|i| (xs(i), (mean[i] - sd[i]).max(0.0))));
            c.draw_series(std::iter::once(Polygon::new(band, color.mix(0.2).filled())))?;
        }
        c.draw_series(LineSeries::new(
            mean.iter().enumerate().map(|(i, y)| (xs(i), *y)),
            color.stroke_width(2),
        ))?
        .label(label.as_str())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    Ok(())
}

/// The folders holding one curriculum each: `seed-*` subfolders, or the run itself.
pub fn seed_runs(run: &Path) -> Vec<PathBuf> {
    let mut seeds: Vec<PathBuf> = std::fs::read_dir(run)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.is_dir()
                        && p.file_name()
                            .is_some_and(|n| n.to_string_lossy().starts_with("seed-"))
                })
                .collect()
        })
        .unwrap_or_default();
    seeds.sort();
    if seeds.is_empty() {
        vec![run.to_path_buf()]
    } else {
        seeds
    }
}

/// Writes `plots/results.png`: reward and steps per episode, reuse (top) against
/// scratch (bottom), as in the paper's results figure; over every seed of the run.
pub fn results_figure(run: &Path) -> Result<PathBuf> {
    register_font();
    let runs = seed_runs(run);
    let load = |d: &str| -> Result<Vec<Curve>> {
        runs.iter()
            .map(|r| Curve::read(&r.join(d).join("metrics.csv")))
            .collect()
    };
    let s1 = load("stage1").context("a curriculum run folder holds stage1/metrics.csv")?;
    let reuse = [s1.clone(), load("reuse-stage2")?, load("reuse-stage3")?];
    let mut scratch = vec![s1];
    for d in ["scratch-stage2", "scratch-stage3"] {
        if let Ok(c) = load(d) {
            scratch.push(c);
        }
    }
    let (w, h) = (1400u32, 900u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let panes = root.split_evenly((2, 2));
        let pick = |arm: &[Vec<Curve>],
                    f: fn(&Curve) -> Vec<f64>|
         -> Vec<(Option<marta_vocab::Stage>, Vec<Vec<f64>>)> {
            arm.iter()
                .map(|seeds| (seeds[0].stage, seeds.iter().map(f).collect()))
                .collect()
        };
        let suffix = if runs.len() > 1 {
            format!(" ({} seeds)", runs.len())
        } else {
            String::new()
        };
        chart(
            &panes[0],
            &format!("Reward per episode, reusing the previous stage{suffix}"),
            "reward",
            &stage_series(&pick(&reuse, |c| c.reward.clone())),
            true,
        )?;
        chart(
            &panes[1],
            &format!("Actions per episode, reusing the previous stage{suffix}"),
            "steps",
            &stage_series(&pick(&reuse, |c| c.steps.clone())),
            true,
        )?;
        chart(
            &panes[2],
            &format!("Reward per episode, from scratch{suffix}"),
            "reward",
            &stage_series(&pick(&scratch, |c| c.reward.clone())),
            true,
        )?;
        chart(
            &panes[3],
            &format!("Actions per episode, from scratch{suffix}"),
            "steps",
            &stage_series(&pick(&scratch, |c| c.steps.clone())),
            true,
        )?;
        root.present()?;
    }
    let dir = run.join("plots");
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("results.png");
    viz::write_png(&path, w, h, &buf, 1)?;
    Ok(path)
}

/// Bins of episodes the actions figure aims for per stage.
pub const BINS: usize = 25;

/// A colour per action id − 1, by group: motor blues and greens (stay grey), fovea
/// oranges and browns, attention-guided reds and pinks, top-down purples and cyan.
pub const ACTION_COLORS: [RGBColor; crate::metrics::ACTIONS] = [
    RGBColor(127, 127, 127),
    RGBColor(31, 119, 180),
    RGBColor(174, 199, 232),
    RGBColor(44, 160, 44),
    RGBColor(152, 223, 138),
    RGBColor(255, 127, 14),
    RGBColor(255, 187, 120),
    RGBColor(140, 86, 75),
    RGBColor(196, 156, 148),
    RGBColor(188, 189, 34),
    RGBColor(214, 39, 40),
    RGBColor(255, 152, 150),
    RGBColor(227, 119, 194),
    RGBColor(247, 182, 210),
    RGBColor(148, 103, 189),
    RGBColor(197, 176, 213),
    RGBColor(23, 190, 207),
];

/// A colour per episode ending, in [`marta_vocab::EpisodeEnd::ALL`]'s order (fell,
/// joint limit, no salience, max steps).
pub const END_COLORS: [RGBColor; 4] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
];

/// One stage folder's episodes, over every seed, in bins of `size` episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Binned {
    /// Episodes per bin.
    pub size: usize,
    /// Per bin: its first and last episode.
    pub episodes: Vec<(u32, u32)>,
    /// Per bin: actions taken, by id − 1; `None` when some row has no action counts.
    pub actions: Option<Vec<[u64; crate::metrics::ACTIONS]>>,
    /// Per bin: episodes by ending, in [`marta_vocab::EpisodeEnd::ALL`]'s order.
    pub ends: Vec<[u64; 4]>,
}

/// Bins the rows of every seed of a stage folder by episode, about [`BINS`] bins.
pub fn bin(seeds: &[Vec<crate::metrics::MetricsRow>]) -> Binned {
    let n = seeds
        .iter()
        .flat_map(|rows| rows.iter().map(|r| r.episode))
        .max()
        .unwrap_or(0) as usize;
    let size = n.div_ceil(BINS).max(1);
    let count = n.div_ceil(size);
    let mut b = Binned {
        size,
        episodes: (0..count)
            .map(|k| ((k * size + 1) as u32, ((k + 1) * size).min(n) as u32))
            .collect(),
        actions: Some(vec![[0; crate::metrics::ACTIONS]; count]),
        ends: vec![[0; 4]; count],
    };
    for r in seeds.iter().flatten() {
        let Some(k) = (r.episode as usize).checked_sub(1).map(|e| e / size) else {
            continue;
        };
        if let Some(e) = marta_vocab::EpisodeEnd::ALL
            .iter()
            .position(|e| *e == r.end)
        {
            b.ends[k][e] += 1;
        }
        match (r.actions, b.actions.as_mut()) {
            (Some(a), Some(all)) => {
                for (t, c) in all[k].iter_mut().zip(a) {
                    *t += u64::from(c);
                }
            }
            _ => b.actions = None,
        }
    }
    b
}

/// One pane of stacked bars: per bin of episodes, the share of each part (`counts`),
/// coloured by `colors`.
fn stacked(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    b: &Binned,
    counts: &[Vec<u64>],
    colors: &[RGBColor],
) -> Result<()> {
    let last = b.episodes.last().map_or(1, |e| e.1).max(1);
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(48)
        .build_cartesian_2d(0u32..last, 0f64..1f64)?;
    c.configure_mesh()
        .x_desc("episode")
        .y_desc("share")
        .label_style(("sans-serif", 13))
        .disable_x_mesh()
        .draw()?;
    for ((first, end), parts) in b.episodes.iter().zip(counts) {
        let total = parts.iter().sum::<u64>().max(1) as f64;
        let mut low = 0.0;
        for (part, color) in parts.iter().zip(colors) {
            let high = low + *part as f64 / total;
            if *part > 0 {
                c.draw_series(std::iter::once(Rectangle::new(
                    [(first - 1, low), (*end, high)],
                    color.filled(),
                )))?;
            }
            low = high;
        }
    }
    Ok(())
}

/// One legend row at height `y`: `heading`, then a swatch and label per entry.
fn legend(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    y: i32,
    heading: &str,
    entries: &[(String, RGBColor)],
) -> Result<()> {
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    area.draw(&Text::new(heading, (12, y - 1), font.clone()))?;
    let mut x = 92;
    for (label, color) in entries {
        area.draw(&Rectangle::new([(x, y), (x + 14, y + 14)], color.filled()))?;
        area.draw(&Text::new(label.as_str(), (x + 19, y - 1), font.clone()))?;
        let (w, _) = area.estimate_text_size(label, &font)?;
        x += 19 + w as i32 + 18;
    }
    Ok(())
}

/// Writes `plots/actions.png`: per stage folder, over every seed, the share of each
/// action and how the episodes ended, per bin of episodes over training. Without
/// action counts (a `metrics.csv` written before them) only the endings are drawn.
pub fn actions_figure(run: &Path) -> Result<PathBuf> {
    register_font();
    let runs = seed_runs(run);
    let mut stages = Vec::new();
    for (dir, _, _) in crate::curriculum::STAGE_DIRS {
        let rows: Result<Vec<_>, _> = runs
            .iter()
            .map(|r| crate::metrics::read(&r.join(dir).join("metrics.csv")))
            .collect();
        match rows {
            Ok(rows) => stages.push((dir, bin(&rows))),
            Err(e) if dir == "stage1" => {
                return Err(anyhow::Error::from(e)
                    .context("a curriculum run folder holds stage1/metrics.csv"));
            }
            // A curriculum without a scratch arm.
            Err(_) if dir.starts_with("scratch") => {}
            Err(e) => return Err(e.into()),
        }
    }
    let with_actions = stages.iter().all(|(_, b)| b.actions.is_some());
    let (w, band, row) = (1600u32, 110u32, 260u32);
    let h = band + row * stages.len() as u32;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, body) = root.split_vertically(band);
        let seeds = if runs.len() > 1 {
            format!(", {} seeds together", runs.len())
        } else {
            String::new()
        };
        top.draw(&Text::new(
            format!("What Marta did and how her episodes ended, over training{seeds}"),
            (12, 6),
            ("sans-serif", 22).into_font().color(&BLACK),
        ))?;
        let ends: Vec<(String, RGBColor)> = marta_vocab::EpisodeEnd::ALL
            .iter()
            .zip(END_COLORS)
            .map(|(e, c)| (e.name().to_string(), c))
            .collect();
        if with_actions {
            let actions: Vec<(String, RGBColor)> = (0..crate::metrics::ACTIONS)
                .filter_map(marta_vocab::ActionId::from_index)
                .map(|a| {
                    (
                        format!("{} {}", a.get(), a.name()),
                        ACTION_COLORS[a.index()],
                    )
                })
                .collect();
            legend(&top, 38, "actions", &actions[..10])?;
            legend(&top, 62, "", &actions[10..])?;
        } else {
            top.draw(&Text::new(
                "No action shares: these metrics.csv files predate the per-action counts.",
                (12, 37),
                ("sans-serif", 15).into_font().color(&BLACK),
            ))?;
        }
        legend(&top, 86, "endings", &ends)?;
        let rows = body.split_evenly((stages.len().max(1), 1));
        for ((dir, b), area) in stages.iter().zip(&rows) {
            let per = if b.size == 1 {
                "per episode".to_string()
            } else {
                format!("per {} episodes", b.size)
            };
            let ends: Vec<Vec<u64>> = b.ends.iter().map(|e| e.to_vec()).collect();
            let end_title = format!("{dir}: how episodes ended, {per}");
            match &b.actions {
                Some(actions) if with_actions => {
                    let (left, right) = area.split_horizontally(w * 3 / 5);
                    let counts: Vec<Vec<u64>> = actions.iter().map(|a| a.to_vec()).collect();
                    stacked(
                        &left,
                        &format!("{dir}: share of actions, {per}"),
                        b,
                        &counts,
                        &ACTION_COLORS,
                    )?;
                    stacked(&right, &end_title, b, &ends, &END_COLORS)?;
                }
                _ => stacked(area, &end_title, b, &ends, &END_COLORS)?,
            }
        }
        root.present()?;
    }
    let dir = run.join("plots");
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("actions.png");
    viz::write_png(&path, w, h, &buf, 1)?;
    Ok(path)
}

/// The camera view, the salience over it and the salience map, winner outlined.
fn camera_tiles(frame: &Frame, salience: &Salience, side: u32) -> [Vec<u8>; 3] {
    let n = frame.pixels();
    let camera = viz::resize(&frame.rgb[..3 * n], frame.width, frame.height, side);
    let mut overlay = viz::salience_overlay(&camera, side, &salience.salience);
    let mut map = viz::resize(
        &viz::map_rgb(
            &salience.salience,
            salience.salience.iter().copied().fold(1e-6, f32::max),
        ),
        16,
        16,
        side,
    );
    if salience.flags & salience_flags::WINNER != 0 {
        viz::outline_cell(
            &mut overlay,
            side,
            salience.winner_cell as usize,
            [0, 255, 255],
            3,
        );
        viz::outline_cell(
            &mut map,
            side,
            salience.winner_cell as usize,
            [255, 255, 255],
            3,
        );
    }
    [camera, overlay, map]
}

/// Writes `plots/panel.png`: stage `stage`'s memory, frozen, run for `step` steps of
/// one episode; then the camera view, the salience map with the winner, and a
/// top-down view of the positions.
pub fn panel(run: &Path, cfg: &StageConfig, step: u32) -> Result<PathBuf> {
    let first = seed_runs(run).remove(0);
    let memory = crate::validate::memory_for(&first, cfg.stage)?
        .ok_or_else(|| InputError(format!("{}: no stage-{} memory", run.display(), cfg.stage)))?;
    let m = ProceduralMemory::load_for_stage(&memory, cfg.stage)
        .map_err(|e| InputError(e.to_string()))?;
    let mut lockstep = crate::train::inproc_agent(cfg, m, Mode::Test)?;
    let mut frame = Frame::boxed();
    let mut salience = Salience::boxed();
    let mut path = Vec::new();
    let mut taken = false;
    lockstep.run_episode(
        1,
        marta_cognition::episode_seed(cfg.training.seed, cfg.stage, 1),
        |log, f, s| {
            if !taken {
                path.push((f.pioneer[0], f.pioneer[1]));
            }
            if !taken && (log.header.step >= step || log.end != 0) {
                *frame = *f;
                *salience = *s;
                taken = true;
            }
        },
    )?;
    let (w, h, tiled) = panel_image(cfg, &frame, &salience, &path)?;
    let dir = run.join("plots");
    std::fs::create_dir_all(&dir)?;
    let out = dir.join("panel.png");
    viz::write_png(&out, w, h, &tiled, 1)?;
    Ok(out)
}

/// The titles of the panel's panes, left to right.
pub const PANEL_TITLES: [&str; 4] = [
    "camera",
    "salience over camera + winner",
    "salience map L + winner",
    "arena from above",
];

/// The paper-style panel of one step, each pane titled: the camera view, the salience
/// over it with the winner, the 16×16 salience map L with the winner, and the arena
/// from above with the Pioneer's `path`.
pub fn panel_image(
    cfg: &StageConfig,
    frame: &Frame,
    salience: &Salience,
    path: &[(f32, f32)],
) -> Result<(u32, u32, Vec<u8>)> {
    let side = 320u32;
    let [camera, overlay, map] = camera_tiles(frame, salience, side);
    let tmp = std::env::temp_dir().join(format!("marta-overview-{}.png", std::process::id()));
    let c = frame.camera;
    let pioneer = Pose::from_parts(
        Vec3::new(frame.pioneer[0], frame.pioneer[1], 0.12),
        Rot3::from_rotation_z(frame.pioneer[2]),
    );
    let world = marta_sim::World::new(&cfg.sim(), 0);
    let renderer_intrinsics = marta_sim::Intrinsics::new(&cfg.camera);
    viz::draw_overview(
        &tmp,
        &viz::Overview {
            arena_size: cfg.world.arena_size,
            arena_center: cfg.world.arena_center,
            blocks: &world.info().blocks,
            pioneer_path: path,
            pioneer,
            pioneer_half: pioneer_half_extents(),
            camera: Pose::from_parts(
                Vec3::new(c[0], c[1], c[2]),
                Rot3::from_xyzw(c[3], c[4], c[5], c[6]),
            ),
            intrinsics: renderer_intrinsics,
        },
        side,
    )?;
    let overview = decode_png(&tmp)?;
    let _ = std::fs::remove_file(&tmp);
    viz::tile_titled(&[camera, overlay, map, overview], &PANEL_TITLES, side, 4)
}

fn decode_png(path: &Path) -> Result<Vec<u8>> {
    let f = std::fs::File::open(path)?;
    let mut r = png::Decoder::new(std::io::BufReader::new(f)).read_info()?;
    let mut buf = vec![0; r.output_buffer_size().context("png size")?];
    let info = r.next_frame(&mut buf)?;
    buf.truncate(info.buffer_size());
    Ok(buf)
}

/// The stage folder whose config and memory the panel of `stage` shows.
fn panel_dir(stage: marta_vocab::Stage) -> &'static str {
    match stage {
        marta_vocab::Stage::One => "stage1",
        marta_vocab::Stage::Two => "reuse-stage2",
        marta_vocab::Stage::Three => "reuse-stage3",
    }
}

/// The figures of a curriculum run: `plots/results.png`, `plots/actions.png` and the
/// panel of `stage` at `step`.
pub fn figures(run: &Path, stage: marta_vocab::Stage, step: u32) -> Result<Vec<PathBuf>> {
    let first = seed_runs(run).remove(0);
    let cfg = StageConfig::load(&first.join(panel_dir(stage)).join("config.toml"))?;
    Ok(vec![
        results_figure(run)?,
        actions_figure(run)?,
        panel(run, &cfg, step)?,
    ])
}

/// `marta report`: the results figure, the validation table (when the run has none)
/// and the panel of `stage` at `step`; returns the files written.
pub fn write_all(
    run: &Path,
    stage: marta_vocab::Stage,
    step: u32,
    scenarios: &Path,
    validation_episodes: Option<u32>,
) -> Result<Vec<PathBuf>> {
    let table = run.join("validation.md");
    let first = seed_runs(run).remove(0);
    if !table.exists() {
        let verdicts = crate::validate::run(&first, scenarios, "all", validation_episodes)?;
        crate::validate::write_table(&table, &verdicts)?;
    }
    let mut files = figures(run, stage, step)?;
    files.insert(1, table);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{ACTIONS, MetricsRow};
    use marta_runtime::EpisodeSummary;
    use marta_vocab::{EpisodeEnd, Stage};

    /// `n` episodes of 10 steps: action 2 in the first half, action 12 after; every
    /// third ends on a joint limit.
    fn rows(n: u32) -> Vec<MetricsRow> {
        (1..=n)
            .map(|e| {
                let mut s = EpisodeSummary::new(e);
                s.steps = 10;
                s.actions[if e <= n / 2 { 1 } else { 11 }] = 10;
                s.end = Some(if e % 3 == 0 {
                    EpisodeEnd::JointLimit
                } else {
                    EpisodeEnd::MaxSteps
                });
                MetricsRow::new(Stage::Three, &s, 1).unwrap()
            })
            .collect()
    }

    #[test]
    fn episodes_are_binned_over_every_seed() {
        let b = bin(&[rows(60), rows(60)]);
        // 60 episodes in bins of 3 (about 25 bins, whole episodes each).
        assert_eq!(b.size, 3);
        assert_eq!(b.episodes.len(), 20);
        assert_eq!((b.episodes[0], b.episodes[19]), ((1, 3), (58, 60)));
        let actions = b.actions.unwrap();
        assert_eq!((actions[0][1], actions[0][11]), (60, 0));
        assert_eq!((actions[19][1], actions[19][11]), (0, 60));
        // One joint limit and two max-steps per bin, for each of the two seeds.
        assert_eq!(b.ends[0], [0, 2, 0, 4]);
        let short = bin(&[rows(7)]);
        assert_eq!((short.size, short.episodes.len()), (1, 7));
    }

    #[test]
    fn rows_without_action_counts_bin_with_the_actions_unknown() {
        let mut old = rows(10);
        old[4].actions = None;
        let b = bin(&[old]);
        assert!(b.actions.is_none());
        assert_eq!(
            b.ends.iter().map(|e| e.iter().sum::<u64>()).sum::<u64>(),
            10
        );
        assert_eq!(ACTION_COLORS.len(), ACTIONS);
    }

    #[test]
    fn the_actions_figure_is_drawn_with_and_without_action_counts() {
        let run = std::env::temp_dir().join(format!("marta-actions-{}", std::process::id()));
        let write = |old: bool| {
            for dir in ["stage1", "reuse-stage2", "reuse-stage3"] {
                let d = run.join(dir);
                std::fs::create_dir_all(&d).unwrap();
                let mut w = crate::metrics::MetricsWriter::new(
                    std::fs::File::create(d.join("metrics.csv")).unwrap(),
                );
                w.write_header().unwrap();
                for mut r in rows(40) {
                    if old {
                        r.actions = None;
                    }
                    w.write(&r).unwrap();
                }
            }
        };
        write(false);
        let p = actions_figure(&run).unwrap();
        let size = |p: &Path| {
            let d = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(p).unwrap()));
            let info = d.read_info().unwrap();
            (info.info().width, info.info().height)
        };
        // No scratch arm: three rows of panes under the legend.
        assert_eq!(size(&p), (1600, 110 + 3 * 260));
        write(true);
        assert_eq!(size(&actions_figure(&run).unwrap()), (1600, 110 + 3 * 260));
        let _ = std::fs::remove_dir_all(&run);
    }
}
