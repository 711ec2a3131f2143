//! `marta bench`: figures for docs/performance.md, measured as medians of repeated
//! batches so that a noisy, shared machine disturbs them less.

mod learners;
mod step;

pub use learners::learners;
pub use step::step_profile;

use crate::hosting::agent::TrainOutcome;
use crate::store::{AppError, Result};
use marta_sim::config::{Backend, RenderConfig};
use marta_sim::{JointTargets, Renderer, SimConfig, World};
use std::time::{Duration, Instant};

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
            let mut r = match Renderer::new(
                &cfg.camera,
                &RenderConfig {
                    backend,
                    ..Default::default()
                },
            ) {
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
            for (what, boxes) in [("scene", &scene[..]), ("no boxes", &[][..])] {
                let t = phases(&mut r, boxes, &cam, 200)?;
                println!(
                    "  where a frame goes ({what:>8}): record {:5.1} µs  submit {:6.1} µs  wait {:6.1} µs  unpack {:5.1} µs  (medians of 200)",
                    t.record.as_secs_f64() * 1e6,
                    t.submit.as_secs_f64() * 1e6,
                    t.wait.as_secs_f64() * 1e6,
                    t.unpack.as_secs_f64() * 1e6,
                );
            }
            render_batched(&mut r, &cfg, batches)?;
            render_parted(&cfg, backend, batches)?;
        }
    }
    Ok(out)
}

/// The median of each phase of `n` frames of `boxes` (the scene, or none: what a frame
/// costs without geometry).
fn phases(
    r: &mut Renderer,
    boxes: &[marta_sim::SceneBox],
    cam: &marta_sim::math::Pose,
    n: usize,
) -> Result<marta_sim::FrameTimes> {
    let mut all = Vec::with_capacity(n);
    for _ in 0..n {
        r.render(boxes, cam)?;
        all.push(r.frame_times());
    }
    let med = |f: fn(&marta_sim::FrameTimes) -> std::time::Duration| {
        let mut v: Vec<f64> = all.iter().map(|t| f(t).as_secs_f64()).collect();
        std::time::Duration::from_secs_f64(median(&mut v))
    };
    Ok(marta_sim::FrameTimes {
        record: med(|t| t.record),
        submit: med(|t| t.submit),
        wait: med(|t| t.wait),
        unpack: med(|t| t.unpack),
    })
}

/// `n` worlds of seeds 1…n, each after one step with its head turned its own way, and
/// the boxes each one shows.
fn views(cfg: &SimConfig, n: usize) -> Vec<(World, Vec<marta_sim::SceneBox>)> {
    (0..n)
        .map(|k| {
            let mut w = World::new(cfg, 1 + k as u64);
            w.step(JointTargets {
                yaw: 0.1 * k as f32 - 0.4,
                pitch: 0.2,
            });
            let mut scene = Vec::new();
            w.scene(&mut scene);
            (w, scene)
        })
        .collect()
}

/// Each world's boxes seen from its camera.
fn scenes_of(worlds: &[(World, Vec<marta_sim::SceneBox>)]) -> Vec<marta_sim::Scene<'_>> {
    worlds
        .iter()
        .map(|(w, s)| marta_sim::Scene {
            boxes: s,
            camera: &w.info().camera,
        })
        .collect()
}

/// `n` empty frames of `res`² pixels.
fn frames_for(n: usize, res: u32) -> Vec<marta_sim::Image> {
    (0..n).map(|_| marta_sim::Image::new(res, res)).collect()
}

/// Aggregate frames/s of batches of 4 and 16 different views in one submission.
fn render_batched(r: &mut Renderer, cfg: &SimConfig, batches: usize) -> Result<()> {
    let res = cfg.camera.width;
    for n in [4usize, 16] {
        let worlds = views(cfg, n);
        let (scenes, mut frames) = (scenes_of(&worlds), frames_for(n, res));
        let per = (200_000 / (res * res * n as u32) as usize).clamp(10, 200);
        let secs = time_median(batches, per, || {
            let mut outs: Vec<_> = frames.iter_mut().map(|f| f.view_mut()).collect();
            r.render_batch(&scenes, &mut outs).map_err(Into::into)
        })?;
        println!(
            "render  {:>6} {:>3}²  {:>8.0} frames/s  in batches of {n} (one submission, one readback)",
            r.backend_name(),
            res,
            n as f64 / secs,
        );
    }
    Ok(())
}

/// Aggregate frames/s of 16 different views split over a renderer per core, the
/// parts drawn at once, each on its own thread, as a `WorldBatch` steps its parts.
fn render_parted(cfg: &SimConfig, backend: Backend, batches: usize) -> Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (res, n) = (cfg.camera.width, 16usize);
    let render = RenderConfig {
        backend,
        ..Default::default()
    };
    let mut parts = (0..cores)
        .map(|_| Renderer::new(&cfg.camera, &render))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let worlds = views(cfg, n);
    let (scenes, mut frames) = (scenes_of(&worlds), frames_for(n, res));
    let chunk = n.div_ceil(cores);
    let per = (200_000 / (res * res * n as u32) as usize).clamp(10, 200);
    let secs = time_median(batches, per, || {
        std::thread::scope(|s| {
            let handles: Vec<_> = parts
                .iter_mut()
                .zip(scenes.chunks(chunk))
                .zip(frames.chunks_mut(chunk))
                .map(|((r, scenes), frames)| {
                    s.spawn(move || {
                        let mut outs: Vec<_> = frames.iter_mut().map(|f| f.view_mut()).collect();
                        r.render_batch(scenes, &mut outs)
                    })
                })
                .collect();
            for h in handles {
                h.join()
                    .map_err(|_| AppError::failed("a renderer's thread panicked"))??;
            }
            Ok(())
        })
    })?;
    println!(
        "render  {:>6} {:>3}²  {:>8.0} frames/s  in batches of {n} over {cores} renderers at once (a part per core)",
        parts[0].backend_name(),
        res,
        n as f64 / secs,
    );
    Ok(())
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

/// The whole pipeline (physics, render, attention, cognition): steps/s of a short
/// stage-1 training per resolution and transport, side by side (`rounds` rounds, each
/// running inproc, threads and processes in turn; medians), then the aggregate
/// steps/s of batches of 1, 4 and 16 worlds at 64² in one process, and of the 16 runs
/// of the batch of 16 trained through one world, one after another (the same work as
/// that batch; all four in turn within each round).
pub fn pipeline(rounds: usize, episodes: u32) -> Result<()> {
    use crate::hosting::agent::Transport;
    use crate::store::config::StageConfig;
    // The pipeline alone: recording has its own benchmark (`bench record`).
    let mut base = StageConfig::default().without_recording_at_all();
    base.training.episodes = episodes;
    let at = |res: u32| {
        let mut cfg = base.clone();
        cfg.camera.width = res;
        cfg.camera.height = res;
        cfg
    };
    let r = Renderer::new(&base.camera, &base.render)?;
    println!(
        "pipeline on {} ({}), {episodes}-episode stage-1 runs recording nothing, median of {rounds}",
        r.backend_name(),
        r.adapter_info().name
    );
    drop(r);
    let order = [Transport::Inproc, Transport::Threads, Transport::Processes];
    for res in [64u32, 128, 256] {
        let cfg = at(res);
        let mut rates: Vec<Vec<f64>> = vec![Vec::new(); 3];
        for round in 0..rounds {
            for (k, t) in order.iter().enumerate() {
                let dir = bench_dir(&format!("{res}-{round}-{k}"));
                let o = match t {
                    Transport::Inproc => crate::running::train::run(&cfg, &dir, None)?,
                    t => crate::hosting::launcher::run(&cfg, &dir, None, *t, None)?,
                };
                let _ = std::fs::remove_dir_all(&dir);
                rates[k].push(o.steps_per_second);
            }
        }
        let med: Vec<f64> = rates.iter_mut().map(|r| median(r)).collect();
        for (k, t) in order.iter().enumerate() {
            println!(
                "pipeline {res:>3}²  {:<9} {:>6.0} steps/s  ({:>5.1}% of inproc)  runs {}",
                t.name(),
                med[k],
                100.0 * med[k] / med[0],
                spread(&rates[k])
            );
        }
    }
    // The batch sizes in turn within each round, so that a slow spell of the
    // machine falls on all of them; last, batch 16's runs through one world.
    let sizes = [(1usize, 1usize), (4, 4), (16, 16), (16, 1)];
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); sizes.len()];
    for round in 0..rounds {
        for (k, &(n, width)) in sizes.iter().enumerate() {
            rates[k].push(batch_rate(&at(64), n, width, round)?);
        }
    }
    let med: Vec<f64> = rates.iter_mut().map(|r| median(r)).collect();
    // The median of the batch of `n` runs through `n` worlds.
    let batch = |n: usize| {
        sizes
            .iter()
            .position(|&s| s == (n, n))
            .map_or(f64::NAN, |k| med[k])
    };
    for (k, &(n, width)) in sizes.iter().enumerate() {
        let line = if n == width {
            format!(
                "batch {n:>2}  {:>6.0} steps/s aggregate  ({:.2}× batch 1)",
                med[k],
                med[k] / batch(1)
            )
        } else {
            format!(
                "batch {n}'s {n} runs through {width} world{}  {:>6.0} steps/s  (batch {n} {:.2}× this)",
                if width == 1 { "" } else { "s" },
                med[k],
                batch(n) / med[k]
            )
        };
        println!("pipeline  64²  {line}  runs {}", spread(&rates[k]));
    }
    Ok(())
}

/// A fresh folder for one benchmark run.
fn bench_dir(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("marta-bench-{}-{name}", std::process::id()))
}

/// The lowest and highest of the samples, as `lo–hi`.
fn spread(samples: &[f64]) -> String {
    spread_to(samples, 0)
}

/// The lowest and highest of the samples, as `lo–hi` with `decimals` decimals.
fn spread_to(samples: &[f64], decimals: usize) -> String {
    let lo = samples.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = samples.iter().copied().fold(0.0, f64::max);
    format!("{lo:.decimals$}–{hi:.decimals$}")
}

/// The agent steps of every episode of these runs.
fn steps_of<'a>(outcomes: impl IntoIterator<Item = &'a TrainOutcome>) -> u64 {
    outcomes
        .into_iter()
        .flat_map(|o| &o.episodes)
        .map(|e| u64::from(e.steps))
        .sum()
}

/// Aggregate steps/s of `n` runs of `cfg` (seeds 1..=n) trained through `width`
/// worlds at once, over the whole wall time: opening each run and each worker's
/// renderer counts, where a lone run's rate counts its episodes only.
pub fn batch_rate(
    cfg: &crate::store::config::StageConfig,
    n: usize,
    width: usize,
    round: usize,
) -> Result<f64> {
    let runs: Vec<_> = (0..n)
        .map(|k| {
            let mut c = cfg.clone();
            c.training.seed = k as u64 + 1;
            crate::running::batch::BatchRun {
                cfg: c,
                out: bench_dir(&format!("batch{n}x{width}-{round}-{k}")),
                from: None,
                resume: false,
            }
        })
        .collect();
    let t = std::time::Instant::now();
    let outcomes = crate::running::batch::train(&runs, width)?;
    let seconds = t.elapsed().as_secs_f64();
    for r in &runs {
        let _ = std::fs::remove_dir_all(&r.out);
    }
    Ok(steps_of(&outcomes) as f64 / seconds)
}

/// Round-trip latency over iceoryx2 between two threads: a small message out and back,
/// and a full frame out with a small reply.
pub fn latency(iterations: usize) -> Result<()> {
    use marta_runtime::ipc::{Delivery, Endpoint};
    use marta_runtime::messages::{Command, Frame, Hello, Message};
    let run = format!("lat{}", std::process::id());
    // The receiving side exists before the echo thread says it is ready.
    let ep = Endpoint::new(&run, "ping", Delivery::Lossless)?;
    let small = ep.outbox::<Command>()?;
    let big = ep.outbox::<Frame>()?;
    let pongs = ep.inbox::<Hello>()?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (run2, stop2) = (run.clone(), std::sync::Arc::clone(&stop));
    let echo = std::thread::Builder::new()
        .stack_size(16 << 20)
        .spawn(move || -> Result<()> {
            let ep = Endpoint::new(&run2, "echo", Delivery::Lossless)?;
            let small = ep.inbox::<Command>()?;
            let big = ep.inbox::<Frame>()?;
            let pong = ep.outbox::<Hello>()?;
            let mut h: Hello = bytemuck::Zeroable::zeroed();
            h.stamp(0, 0);
            pong.send_copy(&h)?; // ready
            while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
                let mut got = false;
                if small.try_receive()?.is_some() {
                    got = true;
                }
                if big.try_receive()?.is_some() {
                    got = true;
                }
                if got {
                    pong.send_copy(&h)?;
                } else {
                    std::thread::yield_now();
                }
            }
            Ok(())
        })?;
    pongs.receive_timeout(&ep, Duration::from_secs(10), None)?;
    let mut cmd: Command = bytemuck::Zeroable::zeroed();
    cmd.stamp(0, 0);
    for (name, frame) in [
        ("small message (40 B)", false),
        ("frame (590 KB, all pixels written)", true),
    ] {
        let mut samples = Vec::with_capacity(iterations);
        for _ in 0..iterations {
            let t = Instant::now();
            if frame {
                big.send_with(|f| -> Result<(), std::convert::Infallible> {
                    f.rgb.fill(7);
                    f.depth.fill(1.0);
                    f.ids.fill(1);
                    f.stamp(0, 0);
                    Ok(())
                })?
                .ok();
            } else {
                small.send_copy(&cmd)?;
            }
            pongs.receive_timeout(&ep, Duration::from_secs(10), None)?;
            samples.push(t.elapsed().as_secs_f64() * 1e6);
        }
        println!(
            "round trip {name}: median {:.1} µs over {iterations}",
            median(&mut samples)
        );
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    echo.join()
        .map_err(|_| AppError::failed("the echo thread panicked"))??;
    Ok(())
}

/// Recording's cost: training at 64² while recording one episode in 20 against not
/// recording (interleaved rounds, medians of wall-clock steps/s, on inproc and
/// processes), then the file size per recorded step at 64² and 256² for each
/// compression.
pub fn record(rounds: usize, episodes: u32) -> Result<()> {
    use crate::hosting::agent::Transport;
    use crate::store::config::StageConfig;
    use marta_record::{Compression, Episodes};
    let base = StageConfig {
        training: crate::store::config::TrainingConfig { episodes, seed: 1 },
        ..StageConfig::default()
    };
    let dir = std::env::temp_dir().join(format!("marta-bench-record-{}", std::process::id()));
    let run = |cfg: &StageConfig, t: Transport| -> Result<(f64, u64)> {
        let _ = std::fs::remove_dir_all(&dir);
        let start = Instant::now();
        let o = crate::running::train::run_on(cfg, &dir, None, t, false)?;
        let steps: u64 = o.episodes.iter().map(|s| u64::from(s.steps)).sum();
        Ok((steps as f64 / start.elapsed().as_secs_f64(), steps))
    };
    println!(
        "training stage 1 at 64², {episodes} episodes, recording 1 in 20 against none (wall clock, median of {rounds} rounds):"
    );
    for t in [Transport::Inproc, Transport::Processes] {
        let (mut off, mut on) = (Vec::new(), Vec::new());
        // Alternating which goes first, so that neither always runs on a warmer machine.
        for round in 0..rounds {
            for recording in [round % 2 == 0, round % 2 != 0] {
                let mut cfg = base.clone();
                cfg.record.episodes = if recording {
                    Episodes::Every(20)
                } else {
                    Episodes::None
                };
                let rate = run(&cfg, t)?.0;
                if recording {
                    on.push(rate)
                } else {
                    off.push(rate)
                }
            }
        }
        let (a, b) = (median(&mut off), median(&mut on));
        println!(
            "  {:<9} none {a:>6.0} steps/s   every:20 {b:>6.0} steps/s   {:+.1}%",
            t.name(),
            100.0 * (b - a) / a
        );
    }
    println!("file size per recorded step (one 2-episode run each, the last episode recorded):");
    for side in [64u32, 256] {
        for c in Compression::ALL {
            let mut cfg = base.clone();
            cfg.training.episodes = 2;
            (cfg.camera.width, cfg.camera.height) = (side, side);
            cfg.record.episodes = Episodes::Last(1);
            cfg.record.compression = c;
            let start = Instant::now();
            run(&cfg, Transport::Inproc)?;
            let seconds = start.elapsed().as_secs_f64();
            let file = marta_record::writer::file_name(
                &crate::hosting::record::recordings_dir(&dir),
                1,
                2,
            );
            let rec = marta_record::Recording::open(&file)?;
            let steps: u64 = rec.meta::<u64>("episode").map(|_| 0).unwrap_or(0)
                + rec
                    .metadata("marta.end")?
                    .get("steps")
                    .and_then(|s| s.parse().ok())
                    .unwrap_or(1);
            println!(
                "  {side:>3}²  {:<5} {:>8.1} KiB/step  ({} steps, {:.1} MiB, run {seconds:.1} s)",
                c.name(),
                rec.len() as f64 / steps as f64 / 1024.0,
                steps,
                rec.len() as f64 / (1 << 20) as f64
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(super::median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(super::median(&mut []).is_nan());
    }
}
