//! The actions figure: per stage folder, the share of each action and of each
//! episode ending, in stacked bars over bins of episodes.

use super::*;
use crate::running::curriculum::{Arm, CurriculumConfig};

/// Bins of episodes the actions figure aims for per stage.
pub const BINS: usize = 25;

/// A colour per action id − 1, by group: motor blues and greens (stay grey), fovea
/// oranges and browns, attention-guided reds and pinks, top-down purples and cyan,
/// stage 4's trace actions olive and dark grey.
pub const ACTION_COLORS: [RGBColor; crate::store::metrics::ACTIONS] = [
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
    RGBColor(128, 128, 0),
    RGBColor(64, 64, 64),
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
    pub actions: Option<Vec<[u64; crate::store::metrics::ACTIONS]>>,
    /// Per bin: episodes by ending, in [`marta_vocab::EpisodeEnd::ALL`]'s order.
    pub ends: Vec<[u64; 4]>,
}

/// Bins the rows of every seed of a stage folder by episode, about [`BINS`] bins.
pub fn bin(seeds: &[Vec<crate::store::metrics::MetricsRow>]) -> Binned {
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
        actions: Some(vec![[0; crate::store::metrics::ACTIONS]; count]),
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
pub(super) fn stacked(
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
pub(super) fn legend(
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

/// The `attentional_actions` reading of the first seed's last stage that has the
/// attentional actions (the default when none has a readable config), which names
/// actions 11–14.
fn attentional_reading(runs: &[PathBuf]) -> marta_cognition::AttentionalActions {
    let folders = runs
        .first()
        .and_then(|r| CurriculumConfig::of_run(r).ok())
        .map(|c| c.folders())
        .unwrap_or_default();
    runs.iter()
        .flat_map(|r| {
            folders
                .iter()
                .rev()
                .map(|f| r.join(&f.dir).join("config.toml"))
        })
        .filter_map(|p| crate::store::config::StageConfig::load(&p).ok())
        .find(|c| c.stage.actions() >= 14) // it has actions 11-14
        .map_or_else(Default::default, |c| c.cognition.attentional_actions)
}

/// Writes `plots/actions.png`: per stage folder, over every seed, the share of each
/// action and how the episodes ended, per bin of episodes over training. Without
/// action counts (a `metrics.csv` written before them) only the endings are drawn.
pub fn actions_figure(run: &Path) -> Result<PathBuf> {
    register_font();
    let runs = seed_runs(run);
    let mut stages = Vec::new();
    let cur = CurriculumConfig::of_run(run)?;
    for f in cur.folders() {
        let (dir, arm) = (f.dir, f.arm);
        let rows: Result<Vec<_>, _> = runs
            .iter()
            .map(|r| crate::store::metrics::read(&r.join(&dir).join("metrics.csv")))
            .collect();
        match rows {
            Ok(rows) => stages.push((dir, bin(&rows))),
            Err(e) if arm == Arm::Both => {
                return Err(e)
                    .context("a curriculum run folder holds its first stage's metrics.csv");
            }
            // A curriculum without a scratch arm.
            Err(_) if arm == Arm::Scratch => {}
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
            let reading = attentional_reading(&runs);
            let actions: Vec<(String, RGBColor)> = (0..crate::store::metrics::ACTIONS)
                .filter_map(marta_vocab::ActionId::from_index)
                .map(|a| {
                    (
                        format!("{} {}", a.get(), reading.action_name(a)),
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
    std::fs::create_dir_all(&dir).at("cannot create", &dir)?;
    let path = dir.join("actions.png");
    viz::write_png(&path, w, h, &buf, 1)?;
    Ok(path)
}
