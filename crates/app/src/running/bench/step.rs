//! Where the time of one 64² step goes, part by part.

use super::{bench_dir, median};
use crate::store::Result;
use marta_sim::config::Backend;
use std::time::{Duration, Instant};

/// Where the time of one 64² stage-1 step goes, per backend: the sim's physics and
/// its frame (record, submit, wait, unpack), attention and cognition, by direct calls
/// over `episodes` episodes (medians of every step, µs); then what crossing processes
/// over iceoryx2 adds per step (processes against inproc, same episodes).
pub fn step_profile(episodes: u32) -> Result<()> {
    use crate::hosting::agent::{Transport, inproc_agent, start_memory, world_seed};
    use crate::hosting::registry::renderer;
    use crate::store::config::StageConfig;
    let mut base = StageConfig::default().without_recording_at_all();
    base.training.episodes = episodes;
    for backend in [Backend::Vulkan, Backend::Gl] {
        let mut cfg = base.clone();
        cfg.render.backend = backend;
        let Ok(mut ring) = inproc_agent(
            &cfg,
            start_memory(&cfg, None)?,
            marta_cognition::Mode::Train,
        ) else {
            println!("step {backend:?}: no adapter");
            continue;
        };
        let mut phases: [Vec<f64>; 8] = Default::default();
        for episode in 1..=episodes {
            ring.begin(episode, world_seed(&cfg, episode));
            loop {
                // The ring's steps are the graph's: sim, attention, cognition.
                let t0 = Instant::now();
                ring.call(0)?;
                let f = renderer(&ring)?.frame_times();
                let t1 = Instant::now();
                ring.call(1)?;
                let t2 = Instant::now();
                ring.call(2)?;
                let ended = ring.end_cycle(|_, _, _| {})?;
                let t3 = Instant::now();
                let frame = f.record + f.submit + f.wait + f.unpack;
                let us = |d: Duration| d.as_secs_f64() * 1e6;
                let values = [
                    us((t1 - t0).saturating_sub(frame)),
                    us(f.record),
                    us(f.submit),
                    us(f.wait),
                    us(f.unpack),
                    us(t2 - t1),
                    us(t3 - t2),
                    us(t3 - t0),
                ];
                for (v, p) in values.into_iter().zip(&mut phases) {
                    p.push(v);
                }
                if ended.is_some() {
                    break;
                }
            }
        }
        let steps = phases[0].len();
        let m: Vec<f64> = phases.iter_mut().map(|p| median(p)).collect();
        println!(
            "step  64² {:>6}  physics {:5.1}  record {:5.1}  submit {:6.1}  wait {:6.1}  unpack {:5.1}  attention {:5.1}  cognition {:5.1}  = step {:6.1} µs (medians of {steps} steps)",
            renderer(&ring)?.backend_name(),
            m[0],
            m[1],
            m[2],
            m[3],
            m[4],
            m[5],
            m[6],
            m[7]
        );
        let mut per_step = [0.0f64; 2];
        for (k, t) in [Transport::Inproc, Transport::Processes]
            .into_iter()
            .enumerate()
        {
            let dir = bench_dir(&format!("profile-{backend:?}-{k}"));
            let o = match t {
                Transport::Inproc => crate::running::train::run(&cfg, &dir, None)?,
                t => crate::hosting::launcher::run(&cfg, &dir, None, t, None)?,
            };
            let _ = std::fs::remove_dir_all(&dir);
            per_step[k] = 1e6 / o.steps_per_second;
        }
        println!(
            "step  64² {:>6}  inproc {:6.1} µs, processes {:6.1} µs: crossing processes adds {:5.1} µs a step",
            renderer(&ring)?.backend_name(),
            per_step[0],
            per_step[1],
            per_step[1] - per_step[0]
        );
    }
    Ok(())
}
