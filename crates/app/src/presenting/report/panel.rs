//! The paper-style panel of one step: the camera view, the salience over it, the
//! salience map with the winner, and the top-down view.

use super::*;

/// The camera view, the salience over it and the salience map, winner outlined.
pub(super) fn camera_tiles(frame: &Frame, salience: &Salience, side: u32) -> [Vec<u8>; 3] {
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
    let memory = crate::running::validate::memory_for(&first, cfg.stage)?
        .ok_or_else(|| InputError(format!("{}: no stage-{} memory", run.display(), cfg.stage)))?;
    let m =
        Memory::load_for_stage(&memory, cfg.stage).map_err(crate::store::AppError::bad_input)?;
    let mut lockstep = crate::hosting::agent::inproc_agent(cfg, m, Mode::Test)?;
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
    std::fs::create_dir_all(&dir).at("cannot create", &dir)?;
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
    let c = frame.camera;
    let pioneer = Pose::from_parts(
        Vec3::new(frame.pioneer[0], frame.pioneer[1], 0.12),
        Rot3::from_rotation_z(frame.pioneer[2]),
    );
    let world = marta_sim::World::new(&cfg.sim(), 0);
    let renderer_intrinsics = marta_sim::Intrinsics::new(&cfg.camera);
    // Drawn in memory: panels of several runs are drawn at once, in one process.
    let overview = viz::overview_rgb(
        &viz::Overview {
            arena_size: cfg.world.arena_size,
            arena_center: cfg.world.arena_center,
            blocks: &world.info().blocks,
            screens: &cfg.world.screens,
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
    viz::tile_titled(&[camera, overlay, map, overview], &PANEL_TITLES, side, 4)
}

/// The stage folder whose config and memory the panel of `stage` shows: the first of
/// the reuse chain of `run` (one seed's curriculum) that trained a memory of `stage`.
pub(super) fn panel_dir(run: &Path, stage: marta_vocab::Stage) -> Result<PathBuf> {
    crate::running::validate::memory_for(run, stage)?
        .and_then(|m| m.parent().map(Path::to_path_buf))
        .ok_or_else(|| InputError(format!("{}: no stage-{stage} memory", run.display())).into())
}
