//! Trains `runs` stage-1 runs (seeds 1..=runs) of `episodes` episodes at 64², recording
//! nothing, through `width` worlds at once, and prints the aggregate steps/s: a fixed
//! workload for profilers, `batchrun 16 10 16` being `marta bench pipeline`'s batch of
//! 16 and `batchrun 16 10 1` the same runs through one world (width 0 or none: as
//! many worlds as runs).

use marta_experiments::running::batch::{BatchRun, train};
use marta_experiments::store::config::StageConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    marta_sim::render::prepare_headless_process();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: &str| args.get(k).cloned().unwrap_or_else(|| default.into());
    let n: usize = arg(0, "16").parse()?;
    let episodes: u32 = arg(1, "10").parse()?;
    let width = match arg(2, "0").parse()? {
        0 => n,
        w => w,
    };
    let mut base = StageConfig::default().without_recording_at_all();
    base.training.episodes = episodes;
    let root = std::env::temp_dir().join(format!("marta-batchrun-{}", std::process::id()));
    let runs: Vec<BatchRun> = (0..n)
        .map(|k| {
            let mut cfg = base.clone();
            cfg.training.seed = k as u64 + 1;
            BatchRun {
                cfg,
                out: root.join(k.to_string()),
                from: None,
                resume: false,
            }
        })
        .collect();
    let t = std::time::Instant::now();
    let outcomes = train(&runs, width);
    let seconds = t.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&root);
    let steps: u64 = outcomes?
        .iter()
        .flat_map(|o| &o.episodes)
        .map(|e| u64::from(e.steps))
        .sum();
    println!(
        "{n} runs through {width} worlds: {steps} steps in {seconds:.2} s, {:.0} steps/s",
        steps as f64 / seconds
    );
    Ok(())
}
