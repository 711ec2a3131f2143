//! The decision maker: ε-greedy over the recalled Q-row, with the curiosity drive.

pub use marta_vocab::Choice;
use rand::RngExt;
use rand::rngs::StdRng;

/// ε for `episode` (1-based) of `episodes`: linear from `start` at the first episode
/// to `end` at the last.
pub fn epsilon(episode: u32, episodes: u32, start: f32, end: f32) -> f32 {
    if episodes <= 1 {
        return start;
    }
    let t = (episode.clamp(1, episodes) - 1) as f32 / (episodes - 1) as f32;
    start + (end - start) * t
}

/// The curiosity drive's activation: the share of `total` actions not yet tried,
/// rounded up to a step of 0.2 (computed in integers, so 0.2 steps are exact).
pub fn curiosity(untried: usize, total: usize) -> f32 {
    if total == 0 {
        return 0.0;
    }
    (5 * untried).div_ceil(total) as f32 / 5.0
}

/// The greedy action index: the largest value, the lowest index on ties.
pub fn greedy(row: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in row.iter().enumerate().skip(1) {
        if *v > row[best] {
            best = i;
        }
    }
    best
}

/// Chooses an action index from `row`. `tried` is the bitmask of action indices tried
/// in this state this episode; `curious` enables the motivation drive.
pub fn decide(
    row: &[f32],
    epsilon: f32,
    tried: u32,
    curious: bool,
    rng: &mut StdRng,
) -> (usize, Choice) {
    let n = row.len();
    if epsilon > 0.0 && rng.random::<f32>() < epsilon {
        return (rng.random_range(0..n), Choice::Explore);
    }
    if curious {
        let mask = if n >= 32 { u32::MAX } else { (1u32 << n) - 1 };
        let untried = (mask & !tried).count_ones() as usize;
        let c = curiosity(untried, n);
        if c > 0.0 && rng.random::<f32>() < c {
            let k = rng.random_range(0..untried);
            if let Some(i) = (0..n).filter(|i| tried & (1 << i) == 0).nth(k) {
                return (i, Choice::Curious);
            }
        }
    }
    (greedy(row), Choice::Exploit)
}
