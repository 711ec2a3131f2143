//! The results figure: reward and steps per episode, reuse against scratch, as charts
//! of series with their moving averages.

use super::*;
use crate::running::curriculum::Arm;

/// Episodes of the moving average.
pub const WINDOW: usize = 10;

/// The moving average over `w` episodes (shorter at the start).
pub fn moving_average(v: &[f64], w: usize) -> Vec<f64> {
    (0..v.len())
        .map(|i| {
            let lo = (i + 1).saturating_sub(w);
            v[lo..=i].iter().sum::<f64>() / (i + 1 - lo) as f64
        })
        .collect()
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
pub(super) fn stage_series(curves: &[(Option<marta_vocab::Stage>, Vec<Vec<f64>>)]) -> Vec<Series> {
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
            .map(|i| {
                crate::store::metrics::mean_sd(&averaged.iter().map(|a| a[i]).collect::<Vec<_>>())
            })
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
    let cur = crate::running::curriculum::CurriculumConfig::of_run(run)?;
    let (mut reuse, mut scratch) = (Vec::new(), Vec::new());
    for f in cur.folders() {
        let c = load(&f.dir)
            .with_context(|| format!("a curriculum run folder holds {}/metrics.csv", f.dir))?;
        match f.arm {
            Arm::Both => {
                reuse.push(c.clone());
                scratch.push(c);
            }
            Arm::Reuse => reuse.push(c),
            Arm::Scratch => scratch.push(c),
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
    std::fs::create_dir_all(&dir).at("cannot create", &dir)?;
    let path = dir.join("results.png");
    viz::write_png(&path, w, h, &buf, 1)?;
    Ok(path)
}
