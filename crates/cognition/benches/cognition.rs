//! One decide + learn step of the cognitive system.

use criterion::{Criterion, criterion_group, criterion_main};
use marta_cognition::procedural::Memory;
use marta_cognition::{Cognition, CognitionConfig, LearnerKind, Mode, Observation, WinnerInfo};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let stages = [marta_cognition::Stage::One, marta_cognition::Stage::Three];
    let cases = LearnerKind::all().flat_map(|learner| stages.map(|stage| (stage, learner)));
    for (stage, learner) in cases {
        let cfg = CognitionConfig {
            learner,
            curiosity: stage > marta_cognition::Stage::One,
            volition: stage == marta_cognition::Stage::Three,
            max_steps: 1_000_000,
            ..Default::default()
        };
        let memory = Memory::empty(&cfg, stage, 1);
        let mut cog = Cognition::new(&cfg, stage, memory, Mode::Train).expect("valid");
        cog.begin_episode(1, 200, 1);
        let maps: Vec<[f32; 256]> = (0..64)
            .map(|k| {
                let mut l = [0.05f32; 256];
                l[(k * 53) % 256] = 0.9;
                l[(k * 91 + 7) % 256] = 0.6;
                l
            })
            .collect();
        let mut k = 0usize;
        // The default learner (the table) keeps its old names, so earlier results
        // still compare.
        let name = if learner == LearnerKind::default() {
            format!("cognition decide+learn stage {stage}")
        } else {
            format!("cognition decide+learn {} stage {stage}", learner.name())
        };
        c.bench_function(&name, |b| {
            b.iter(|| {
                k += 1;
                let l = &maps[k % maps.len()];
                let cell = (k * 53) % 256;
                let obs = Observation {
                    salience: l,
                    winner: Some(WinnerInfo {
                        cell,
                        top_down: false,
                        color: [200.0, 0.0, 0.0],
                        depth: 1.0,
                        moving: false,
                    }),
                    top_down_at_winner: Some(0.75),
                    fell: false,
                    limit: None,
                    sighting: Default::default(),
                };
                let cmd = cog.step(black_box(&obs)).command;
                if cog.ended() {
                    cog.begin_episode(1, 200, k as u64);
                }
                black_box(cmd)
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
