//! `marta render`: run the world for some steps and write what Marta sees as PNGs,
//! with a top-down overview of the arena.

use crate::presenting::viz;
use crate::store::Result;
use crate::store::config::StageConfig;
use marta_sim::world::pioneer_half_extents;
use marta_sim::{JointTargets, Renderer, World};
use std::path::{Path, PathBuf};

/// What `render` wrote.
#[derive(Debug)]
pub struct RenderOutput {
    /// The PNG files.
    pub files: Vec<PathBuf>,
    /// The backend that rendered, e.g. `gl`.
    pub backend: String,
}

/// Runs `steps` agent steps with a slow yaw sweep, then renders the camera view.
pub fn run(cfg: &StageConfig, out: &Path, seed: u64, steps: u32) -> Result<RenderOutput> {
    crate::store::folder::create_folder(out)?;
    let sim = cfg.sim();
    let mut world = World::new(&sim, seed);
    let mut renderer = Renderer::new(&sim.camera, &sim.render)?;
    let backend = renderer.backend_name();
    tracing::info!(%backend, adapter = %renderer.adapter_info().name, "rendering");
    let mut path = vec![(world.info().pioneer.x, world.info().pioneer.y)];
    let m = &sim.world.marta;
    for k in 0..steps {
        // Sweep the head slowly across half the yaw range, looking slightly down.
        let phase = k as f32 / steps.max(1) as f32 * std::f32::consts::TAU;
        let t = JointTargets {
            yaw: 0.5 * m.yaw_limits[1] * phase.sin(),
            pitch: m.start_pitch,
        };
        let info = world.step(t);
        path.push((info.pioneer.x, info.pioneer.y));
    }
    let mut scene = Vec::new();
    world.scene(&mut scene);
    let info = world.info().clone();
    let frame = renderer.render(&scene, &info.camera)?;
    let (w, h) = (frame.width, frame.height);
    let s = viz::display_scale(w);
    let files = vec![
        out.join("camera.png"),
        out.join("depth.png"),
        out.join("ids.png"),
        out.join("overview.png"),
    ];
    viz::write_png(&files[0], w, h, &frame.rgb, s)?;
    viz::write_png(&files[1], w, h, &viz::depth_rgb(frame, 8.0), s)?;
    viz::write_png(&files[2], w, h, &viz::ids_rgb(frame), s)?;
    viz::draw_overview(
        &files[3],
        &viz::Overview {
            arena_size: sim.world.arena_size,
            arena_center: sim.world.arena_center,
            blocks: &info.blocks,
            screens: &sim.world.screens,
            pioneer_path: &path,
            pioneer: info.pioneer.pose(),
            pioneer_half: pioneer_half_extents(),
            camera: info.camera,
            intrinsics: *renderer.intrinsics(),
        },
        512,
    )?;
    Ok(RenderOutput { files, backend })
}
