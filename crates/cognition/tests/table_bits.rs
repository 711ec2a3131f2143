//! The table learner's bits are pinned: a synthetic run of every stage, in training
//! and in test mode, hashes to what it gave before the network learner existed
//! (pinned again when the readings of the motor and top-down terms, the no-salience
//! end and the reward's bonus term changed the reports).

#![allow(clippy::unwrap_used)]

use marta_cognition::memory::ProceduralMemory;
use marta_cognition::{
    Cognition, CognitionConfig, CuriosityScope, Mode, Observation, Stage, WinnerInfo,
};

/// FNV-1a over bytes.
fn fnv(h: u64, bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(h, |h, &x| (h ^ u64::from(x)).wrapping_mul(0x100_0000_01b3))
}

/// Steps `cog` through `episodes` episodes of synthetic observations and folds every
/// report (its Debug text, which prints each float exactly) into `h`.
fn run(cog: &mut Cognition, episodes: u32, seed: u64, mut h: u64) -> u64 {
    for ep in 1..=episodes {
        cog.begin_episode(ep, episodes, seed + u64::from(ep));
        for k in 0..300usize {
            let mut l = [0.05f32; 256];
            let cell = (k * 53 + ep as usize * 11) % 256;
            l[cell] = 0.9;
            l[(k * 91 + 7) % 256] = 0.6;
            let obs = Observation {
                salience: &l,
                winner: (k % 17 != 0).then_some(WinnerInfo {
                    cell,
                    top_down: k % 5 == 0,
                    color: [200.0, 0.0, 0.0],
                    depth: 1.0 + (k % 4) as f32,
                    moving: k % 2 == 0,
                }),
                top_down_at_winner: Some((k % 10) as f32 / 10.0),
                fell: k == 250 && ep % 3 == 0,
                limit: None,
                sighting: Default::default(),
            };
            h = fnv(h, before_stage4(format!("{:?}", cog.step(&obs))).as_bytes());
            if cog.ended() {
                break;
            }
        }
    }
    h
}

/// A report as it printed before stage 4 existed: 17 Q-values, and neither the
/// sighting, the reappearance nor the reacquisition term (stages 1–3 give none of them, so the
/// pinned hash holds only if every earlier field kept its bits).
fn before_stage4(text: String) -> String {
    let text = text
        .replace(", sighting: Sighting { hidden: false, in_gaze: false }", "")
        .replace(", reappeared: false", "")
        .replace(", reacquire: 0.0", "");
    let start = text.find("q_values: [").unwrap() + "q_values: [".len();
    let end = start + text[start..].find(']').unwrap();
    let values: Vec<&str> = text[start..end].split(", ").collect();
    assert_eq!(
        values[17..],
        ["0.0", "0.0"],
        "stage 4's actions are not in stages 1-3"
    );
    format!(
        "{}{}{}",
        &text[..start],
        values[..17].join(", "),
        &text[end..]
    )
}

#[test]
fn the_table_learner_gives_the_bits_it_gave_before_the_network_learner() {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut memory = ProceduralMemory::new(Stage::One, 10);
    for (stage, scope) in [
        (Stage::One, CuriosityScope::Episode),
        (Stage::Two, CuriosityScope::Memory),
        (Stage::Three, CuriosityScope::State),
    ] {
        let cfg = CognitionConfig {
            curiosity: stage > Stage::One,
            volition: stage == Stage::Three,
            curiosity_scope: scope,
            ..Default::default()
        };
        let mut cog = Cognition::new(&cfg, stage, memory.clone(), Mode::Train).unwrap();
        h = run(&mut cog, 12, 100 * u64::from(stage.number()), h);
        let bytes = cog.into_memory().to_bytes();
        h = fnv(h, &bytes);
        memory = ProceduralMemory::from_bytes(&bytes, std::path::Path::new("m")).unwrap();
        let mut test = Cognition::new(&cfg, stage, memory.clone(), Mode::Test).unwrap();
        h = run(&mut test, 2, 7, h);
    }
    assert_eq!(format!("{h:016x}"), "e4de1f2f0f73d39c");
}
