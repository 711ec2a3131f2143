//! A batch of worlds: each world's frames and bodies are the bits the sim codelet
//! gives that world alone, on every backend present; worlds of other cameras are
//! refused.

#![allow(clippy::unwrap_used)]

use marta_runtime::Codelet;
use marta_runtime::messages::{Body, Command, Frame, Message};
use marta_sim::codelet::SimCodelet;
use marta_sim::config::Backend;
use marta_sim::{BatchError, SimConfig, WorldBatch};

fn config(backend: Backend) -> SimConfig {
    let mut c = SimConfig::default();
    c.camera.width = 64;
    c.camera.height = 64;
    c.render.backend = backend;
    c
}

/// World k's command at tick t: a Begin every 7 ticks (offset by k, so episodes
/// begin out of step), otherwise a head move that depends on k and t.
fn command(k: usize, t: u32, last: &Frame) -> Command {
    if (t + k as u32).is_multiple_of(7) {
        return Command::begin(t + 1, 1000 + k as u64 * 31 + u64::from(t));
    }
    let mut c = *Command::boxed();
    c.yaw_delta = 0.05 * ((k as f32 + 1.0) * (t as f32 * 0.7).sin());
    c.pitch_delta = 0.03 * ((t as f32) * 0.3 + k as f32).cos();
    c.stamp(last.header.episode, last.header.step);
    c
}

fn bytes<T: bytemuck::Pod>(m: &T) -> &[u8] {
    bytemuck::bytes_of(m)
}

/// Three worlds (one waiting every third tick) against three lone sim codelets.
fn batch_matches_lone_worlds(backend: Backend) {
    let cfg = config(backend);
    let n = 3;
    let mut batch = match WorldBatch::new(&vec![cfg.clone(); n]) {
        Ok(b) => b,
        Err(e) if backend == Backend::Vulkan && !vulkan_required() => {
            eprintln!("Vulkan unavailable: {e}");
            return;
        }
        Err(e) => panic!("{e}"),
    };
    let mut lone: Vec<SimCodelet> = (0..n).map(|_| SimCodelet::new(&cfg).unwrap()).collect();
    let mut frames: Vec<Box<Frame>> = (0..n).map(|_| Frame::boxed()).collect();
    let mut bodies: Vec<Box<Body>> = (0..n).map(|_| Body::boxed()).collect();
    let (mut lone_frame, mut lone_body) = (Frame::boxed(), Body::boxed());
    let mut started = [false; 3];
    for t in 0..40u32 {
        let cmds: Vec<Option<Command>> = (0..n)
            .map(|k| {
                let waits = k == 1 && t % 3 == 2;
                let c = if started[k] {
                    command(k, t, &frames[k])
                } else {
                    Command::begin(1, 77 + k as u64)
                };
                (!waits).then_some(c)
            })
            .collect();
        let mut io: Vec<_> = cmds
            .iter()
            .zip(frames.iter_mut().zip(bodies.iter_mut()))
            .map(|(c, (f, b))| c.as_ref().map(|c| (c, &mut **f, &mut **b)))
            .collect();
        batch.process(&mut io).unwrap();
        for (k, c) in cmds.iter().enumerate() {
            let Some(c) = c else { continue };
            started[k] = true;
            lone[k]
                .process(c, (&mut lone_frame, &mut lone_body))
                .unwrap();
            assert!(
                bytes(&*lone_frame) == bytes(&*frames[k]),
                "{backend:?} tick {t}: world {k}'s frame differs from the lone world's"
            );
            assert!(
                bytes(&*lone_body) == bytes(&*bodies[k]),
                "tick {t}: body {k}"
            );
        }
    }
}

fn vulkan_required() -> bool {
    std::env::var("MARTA_REQUIRE_VULKAN").as_deref() == Ok("1")
}

#[test]
fn a_batch_of_worlds_gives_each_world_its_lone_frames_on_gl() {
    batch_matches_lone_worlds(Backend::Gl);
}

#[test]
fn a_batch_of_worlds_gives_each_world_its_lone_frames_on_vulkan() {
    batch_matches_lone_worlds(Backend::Vulkan);
}

#[test]
fn a_batch_of_worlds_with_different_cameras_is_refused() {
    let a = config(Backend::Gl);
    let mut b = a.clone();
    b.camera.width = 128;
    b.camera.height = 128;
    match WorldBatch::new(&[a.clone(), a, b]) {
        Err(e @ BatchError::MixedCameras { index: 2, .. }) => {
            let text = e.to_string();
            assert!(text.contains("128×128"), "{text}");
        }
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("a batch of two cameras was built"),
    }
    assert!(matches!(WorldBatch::new(&[]), Err(BatchError::Empty)));
}
