//! Renders a fixed number of frames of the default scene, for profilers that count
//! work rather than time it: `cargo run --release -p marta-sim --example frames --
//! vulkan 64 300 [batch] [empty]` (backend, size, frames, scenes a submission, and
//! `empty` for frames with no boxes).

use marta_sim::config::RenderConfig;
use marta_sim::render::ImageMut;
use marta_sim::{Backend, Image, JointTargets, Renderer, Scene, SimConfig, World};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    marta_sim::render::prepare_headless_process();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: &str| args.get(k).cloned().unwrap_or_else(|| default.into());
    let backend = match arg(0, "vulkan").as_str() {
        "gl" => Backend::Gl,
        _ => Backend::Vulkan,
    };
    let res: u32 = arg(1, "64").parse()?;
    let frames: usize = arg(2, "300").parse()?;
    let batch: usize = arg(3, "1").parse()?;
    let empty = arg(4, "") == "empty";
    let mut cfg = SimConfig::default();
    cfg.camera.width = res;
    cfg.camera.height = res;
    let mut r = Renderer::new(
        &cfg.camera,
        &RenderConfig {
            backend,
            ..Default::default()
        },
    )?;
    let worlds: Vec<(World, Vec<_>)> = (0..batch)
        .map(|k| {
            let mut w = World::new(&cfg, 1 + k as u64);
            w.step(JointTargets {
                yaw: 0.1 * k as f32 - 0.4,
                pitch: 0.2,
            });
            let mut scene = Vec::new();
            if !empty {
                w.scene(&mut scene);
            }
            (w, scene)
        })
        .collect();
    let mut images: Vec<Image> = (0..batch).map(|_| Image::new(res, res)).collect();
    let mut sum = 0u64;
    for _ in 0..frames.div_ceil(batch) {
        if batch == 1 {
            let (w, s) = &worlds[0];
            let f = r.render(s, &w.info().camera)?;
            sum += u64::from(f.ids[f.ids.len() / 2]);
        } else {
            let scenes: Vec<Scene<'_>> = worlds
                .iter()
                .map(|(w, s)| Scene {
                    boxes: s,
                    camera: &w.info().camera,
                })
                .collect();
            let mut outs: Vec<ImageMut<'_>> = images.iter_mut().map(|i| i.view_mut()).collect();
            r.render_batch(&scenes, &mut outs)?;
            sum += u64::from(images[0].ids[0]);
        }
    }
    println!("{frames} frames, checksum {sum}");
    Ok(())
}
