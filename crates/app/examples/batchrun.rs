//! Trains `runs` stage-1 runs (seeds 1..=runs) of `episodes` episodes at 64², recording
//! nothing, through `width` worlds at once, and prints the aggregate steps/s: a fixed
//! workload for profilers, `batchrun 16 10 16` being `marta bench pipeline`'s batch of
//! 16 and `batchrun 16 10 1` the same runs through one world (width 0 or none: as
//! many worlds as runs).

/// The allocator `marta` runs with, so that the workload is the bench's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use marta_app::running::bench::batch_rate;
use marta_app::store::config::StageConfig;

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
    let mut cfg = StageConfig::default().without_recording_at_all();
    cfg.training.episodes = episodes;
    cfg.camera.width = 64;
    cfg.camera.height = 64;
    let rate = batch_rate(&cfg, n, width, 0)?;
    println!("{n} runs through {width} worlds: {rate:.0} steps/s");
    Ok(())
}
