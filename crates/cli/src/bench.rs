//! `marta bench`: figures for docs/performance.md, measured as medians of repeated
//! batches so that a noisy, shared machine disturbs them less.

use anyhow::Result;
use marta_sim::config::{Backend, RenderConfig};
use marta_sim::{JointTargets, Renderer, SimConfig, World};
use std::time::Instant;

/// The median of some samples (they are sorted in place).
pub fn median(samples: &mut [f64]) -> f64 {
    samples.sort_by(f64::total_cmp);
    let n = samples.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        samples[n / 2]
    } else {
        (samples[n / 2 - 1] + samples[n / 2]) / 2.0
    }
}

/// Times `batches` batches of `per_batch` calls of `f`; returns the median seconds per
/// call.
pub fn time_median(
    batches: usize,
    per_batch: usize,
    mut f: impl FnMut() -> Result<()>,
) -> Result<f64> {
    let mut samples = Vec::with_capacity(batches);
    for _ in 0..batches {
        let t = Instant::now();
        for _ in 0..per_batch {
            f()?;
        }
        samples.push(t.elapsed().as_secs_f64() / per_batch as f64);
    }
    Ok(median(&mut samples))
}

/// One row of the render benchmark.
#[derive(Debug, Clone)]
pub struct RenderFigure {
    /// Backend name.
    pub backend: String,
    /// Adapter name.
    pub adapter: String,
    /// Image side, pixels.
    pub resolution: u32,
    /// Median frames per second, render plus readback.
    pub fps: f64,
}

/// Frames/s with readback at 64², 128² and 256² on each backend that is present.
pub fn render(batches: usize) -> Result<Vec<RenderFigure>> {
    let mut out = Vec::new();
    for backend in [Backend::Gl, Backend::Vulkan] {
        for res in [64u32, 128, 256] {
            let mut cfg = SimConfig::default();
            cfg.camera.width = res;
            cfg.camera.height = res;
            let mut r = match Renderer::new(&cfg.camera, &RenderConfig { backend }) {
                Ok(r) => r,
                Err(e) => {
                    println!("{backend:?}: not present ({e})");
                    break;
                }
            };
            let mut world = World::new(&cfg, 1);
            world.step(JointTargets {
                yaw: 0.3,
                pitch: 0.2,
            });
            let mut scene = Vec::new();
            world.scene(&mut scene);
            let cam = world.info().camera;
            for _ in 0..50 {
                r.render(&scene, &cam)?;
            }
            let per = (200_000 / (res * res) as usize).clamp(50, 500);
            let secs = time_median(batches, per, || {
                r.render(&scene, &cam).map(|_| ()).map_err(Into::into)
            })?;
            let fig = RenderFigure {
                backend: r.backend_name(),
                adapter: r.adapter_info().name.clone(),
                resolution: res,
                fps: 1.0 / secs,
            };
            println!(
                "render  {:>6} {:>3}²  {:>8.0} frames/s  ({:.1} µs/frame)  [{}]",
                fig.backend,
                res,
                fig.fps,
                secs * 1e6,
                fig.adapter
            );
            out.push(fig);
        }
    }
    Ok(out)
}

/// Median cost of one agent step of physics (all sub-steps and the Pioneer), seconds.
pub fn physics(batches: usize) -> Result<f64> {
    let mut results = Vec::new();
    for speed in [0.1f32, 0.3] {
        let mut cfg = SimConfig::default();
        cfg.world.pioneer.speed = speed;
        let mut world = World::new(&cfg, 1);
        let mut k = 0u32;
        let secs = time_median(batches, 500, || {
            k += 1;
            let yaw = 0.8 * ((k / 20) as f32 * 0.7).sin();
            world.step(JointTargets { yaw, pitch: 0.2 });
            Ok(())
        })?;
        println!(
            "physics pioneer {speed} m/s: {:.1} µs/step ({} sub-steps), {:.0} steps/s",
            secs * 1e6,
            cfg.physics.substeps,
            1.0 / secs
        );
        results.push(secs);
    }
    Ok(results[0])
}
