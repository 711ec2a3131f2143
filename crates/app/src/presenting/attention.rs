//! `marta attention`: run the world and attention together, then write every map of
//! the last step as a PNG, the salience map over the camera frame with the winner
//! marked, and one panel with all of them.

use crate::presenting::viz;
use crate::store::Result;
use crate::store::config::StageConfig;
use marta_attention::{Attention, Emphasis, FeatureMap, FrameView, Output, Region, TopDown};
use marta_sim::{Image, JointTargets, Renderer, World};
use std::path::{Path, PathBuf};

/// Tile side of every picture, pixels.
const SIDE: u32 = 256;

/// Runs `steps` steps (a slow head sweep, attention on every frame) and writes the
/// maps of the last one. Returns the files written.
pub fn run(cfg: &StageConfig, out: &Path, seed: u64, steps: u32) -> Result<Vec<PathBuf>> {
    crate::store::folder::create_folder(out)?;
    let (frame, output) = simulate(cfg, seed, steps)?;
    let view = FrameView::new(frame.width, frame.height, &frame.rgb, &frame.depth);
    let top_down = top_down_maps(cfg, view)?;
    let named = pictures(&frame, &output, &top_down);
    let mut files = Vec::new();
    for (name, rgb) in &named {
        let p = out.join(format!("{name}.png"));
        viz::write_png(&p, SIDE, SIDE, rgb, 1)?;
        files.push(p);
    }
    let tiles: Vec<Vec<u8>> = named.into_iter().map(|(_, rgb)| rgb).collect();
    let (w, h, panel) = viz::tile(&tiles, SIDE, 4);
    let p = out.join("panel.png");
    viz::write_png(&p, w, h, &panel, 1)?;
    files.push(p);
    match output.winner {
        Some(w) => tracing::info!(
            cell = w.cell,
            row = w.row(),
            col = w.col(),
            salience = w.salience,
            "winner"
        ),
        None => tracing::info!("no salience"),
    }
    Ok(files)
}

/// Sweeps the head for `steps` steps with attention running; the last frame and output.
fn simulate(cfg: &StageConfig, seed: u64, steps: u32) -> Result<(Image, Output)> {
    let sim = cfg.sim();
    let mut world = World::new(&sim, seed);
    let mut renderer = Renderer::new(&sim.camera, &sim.render)?;
    let mut attention = Attention::new(&cfg.attention)?;
    let control = TopDown::default();
    let mut scene = Vec::new();
    let m = &sim.world.marta;
    for k in 0..steps.max(1) {
        let phase = k as f32 / steps.max(1) as f32 * std::f32::consts::TAU;
        world.step(JointTargets {
            yaw: 0.4 * m.yaw_limits[1] * phase.sin(),
            pitch: m.start_pitch,
        });
        world.scene(&mut scene);
        let f = renderer.render(&scene, &world.info().camera)?;
        let view = FrameView::new(f.width, f.height, &f.rgb, &f.depth);
        attention.step(view, &control)?;
    }
    Ok((renderer.frame().clone(), attention.output().clone()))
}

/// The top-down maps of one frame, each on its own (they do not depend on IOR).
fn top_down_maps(cfg: &StageConfig, view: FrameView<'_>) -> Result<Vec<FeatureMap>> {
    let goals = TopDown {
        emphasis: None,
        goals: marta_attention::Goals {
            color: cfg.cognition.goal_color,
            distance: cfg.cognition.goal_distance,
            region: Region::Centre,
        },
    };
    let mut top_down = Vec::new();
    for td in [Emphasis::Color, Emphasis::Distance, Emphasis::Region] {
        let mut a = Attention::new(&cfg.attention)?;
        let control = TopDown {
            emphasis: Some(td),
            ..goals
        };
        top_down.push(a.step(view, &control)?.top_down_map);
    }
    Ok(top_down)
}

/// Every picture of the panel, by file name, `SIDE` pixels square.
fn pictures(
    frame: &Image,
    output: &Output,
    top_down: &[FeatureMap],
) -> Vec<(&'static str, Vec<u8>)> {
    let camera = viz::resize(&frame.rgb, frame.width, frame.height, SIDE);
    let big = |map: &[f32; 256], max: f32| viz::resize(&viz::map_rgb(map, max), 16, 16, SIDE);
    let mut salience = big(&output.salience.0, output.salience.min_max().1.max(1e-6));
    let mut overlay = viz::salience_overlay(&camera, SIDE, &output.salience.0);
    if let Some(w) = output.winner {
        viz::outline_cell(&mut salience, SIDE, w.cell, [255, 255, 255], 2);
        viz::outline_cell(&mut overlay, SIDE, w.cell, [0, 255, 255], 2);
    }
    vec![
        ("camera", camera),
        ("f_r", big(&output.bottom_up[0].0, 1.0)),
        ("f_g", big(&output.bottom_up[1].0, 1.0)),
        ("f_b", big(&output.bottom_up[2].0, 1.0)),
        ("f_d", big(&output.bottom_up[3].0, 1.0)),
        ("f_color", big(&top_down[0].0, 1.0)),
        ("f_dist", big(&top_down[1].0, 1.0)),
        ("f_reg", big(&top_down[2].0, 1.0)),
        (
            "combined",
            big(&output.combined.0, output.combined.min_max().1.max(1e-6)),
        ),
        ("attentional", big(&output.attentional.0, 2.0)),
        ("salience", salience),
        ("salience_overlay", overlay),
    ]
}
