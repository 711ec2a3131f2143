//! Times what opening a renderer costs: probing the adapter's identity (the first
//! probe of a process and the ones after it), finding it afresh with an instance of
//! its own (what every probe cost before probes were kept), and whole renderers.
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
    for k in 0..3 {
        let t = Instant::now();
        RenderIdentity::find(backend)?;
        println!("found afresh {k}: {:.1} ms", ms(t));
    }
    for k in 0..5 {
        let t = Instant::now();
        let r = Renderer::new(&camera, &render)?;
        println!("renderer {k}: {:.1} ms", ms(t));
        drop(r);
    }
    Ok(())
}
