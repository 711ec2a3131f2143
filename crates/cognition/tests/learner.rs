//! The learner really learns, independent of the simulator: on a chain MDP the same
//! decision maker and Q-learning reach the optimal greedy policy.

#![allow(clippy::unwrap_used)]

use marta_cognition::decision::{decide, epsilon, greedy};
use marta_cognition::learning::q_update;
use marta_cognition::memory::ProceduralMemory;
use rand::SeedableRng;
use rand::rngs::StdRng;

/// A chain of 8 states. Action 0 moves right, action 1 moves left, the other 8 stay.
/// Reaching state 7 pays +1 and ends the episode; every other step pays 0, so the
/// optimal policy moves right everywhere.
fn step(s: u32, a: usize) -> (u32, f32, bool) {
    let next = match a {
        0 => s + 1,
        1 => s.saturating_sub(1),
        _ => s,
    };
    if next == 7 {
        (next, 1.0, true)
    } else {
        (next, 0.0, false)
    }
}

fn train(curious: bool, seed: u64) -> ProceduralMemory {
    let mut m = ProceduralMemory::new(marta_cognition::Stage::One, 10);
    let episodes = 300;
    for ep in 1..=episodes {
        let mut rng = StdRng::seed_from_u64(seed + u64::from(ep));
        let eps = epsilon(ep, episodes, 0.95, 0.0);
        let mut s = 0u32;
        m.recall_or_create(s, 0.01, &mut rng);
        let mut tried = [0u32; 8];
        for _ in 0..100 {
            let (a, _) = decide(m.row(s).unwrap(), eps, tried[s as usize], curious, &mut rng);
            tried[s as usize] |= 1 << a;
            let (next, r, done) = step(s, a);
            m.recall_or_create(next, 0.01, &mut rng);
            let next_row: Vec<f32> = m.row(next).unwrap().to_vec();
            q_update(
                &mut m.row_mut(s).unwrap()[a],
                r,
                (!done).then_some(&next_row[..]),
                0.9,
                0.99,
            );
            s = next;
            if done {
                break;
            }
        }
    }
    m
}

#[test]
fn greedy_policy_after_training_is_optimal_on_a_chain() {
    for curious in [false, true] {
        let m = train(curious, 11);
        for s in 0..7u32 {
            let row = m.row(s).unwrap();
            assert_eq!(greedy(row), 0, "curious={curious} state {s}: {row:?}");
            // And the values approach γ^(distance − 1).
            let expected = 0.99f32.powi(6 - s as i32);
            assert!(
                (row[0] - expected).abs() < 0.05,
                "state {s}: {} vs {expected}",
                row[0]
            );
        }
    }
}
