//! Times what opening a renderer costs: probing the adapter's identity (the first
//! probe of a process and the ones after it), a fresh instance with its adapters (what
//! every probe cost before probes were kept), and whole renderers one after another.
//! `cargo run --release -p marta-sim --example opening -- vulkan` (or `gl`, `auto`).

use marta_sim::config::RenderConfig;
use marta_sim::{Backend, RenderIdentity, Renderer, SimConfig};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    marta_sim::render::prepare_headless_process();
    let backend = match std::env::args().nth(1).as_deref() {
        Some("gl") => Backend::Gl,
        Some("auto") => Backend::Auto,
        _ => Backend::Vulkan,
    };
    let render = RenderConfig {
        backend,
        ..Default::default()
    };
    let camera = SimConfig::default().camera;
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    for k in 0..3 {
        let t = Instant::now();
        let id = RenderIdentity::probe(&render)?;
        println!("probe {k}: {:.1} ms ({id})", ms(t));
    }
    let backends = match backend {
        Backend::Gl => wgpu::Backends::GL,
        Backend::Vulkan => wgpu::Backends::VULKAN,
        Backend::Auto => wgpu::Backends::VULKAN | wgpu::Backends::GL,
    };
    for k in 0..3 {
        let t = Instant::now();
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            flags: wgpu::InstanceFlags::empty(),
            memory_budget_thresholds: Default::default(),
            backend_options: Default::default(),
            display: None,
        });
        let opened = ms(t);
        let adapters = pollster::block_on(instance.enumerate_adapters(backends)).len();
        println!(
            "instance {k}: {opened:.1} ms, with its {adapters} adapter(s) {:.1} ms",
            ms(t)
        );
    }
    for k in 0..5 {
        let t = Instant::now();
        let r = Renderer::new(&camera, &render)?;
        println!("renderer {k}: {:.1} ms", ms(t));
        drop(r);
    }
    Ok(())
}
