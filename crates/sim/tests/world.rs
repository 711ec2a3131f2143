//! World behaviour: motors, falls, limits, the Pioneer and determinism.

#![allow(clippy::unwrap_used)]

use marta_sim::world::pioneer_half_extents;
use marta_sim::{JointTargets, SimConfig, World, object_id};

fn config() -> SimConfig {
    SimConfig::default()
}

#[test]
fn camera_sits_about_058_m_high() {
    let mut cfg = config();
    cfg.world.marta.joint_noise = 0.0;
    cfg.world.marta.start_pitch = 0.0;
    let mut w = World::new(&cfg, 1);
    let info = w
        .step(JointTargets {
            yaw: 0.0,
            pitch: 0.0,
        })
        .clone();
    assert!(
        (info.camera.translation.z - 0.58).abs() < 0.02,
        "{:?}",
        info.camera
    );
    assert!(!info.fell);
}

/// Sub-steps of simulated time until both joints are within `tol` of the targets.
fn time_to_reach(w: &mut World, t: JointTargets, tol: f32) -> Option<f32> {
    let dt = w.config().physics.step_seconds;
    for k in 1..=50 {
        let i = w.step(t);
        if (i.yaw - t.yaw).abs() < tol && (i.pitch - t.pitch).abs() < tol {
            return Some(k as f32 * dt);
        }
    }
    None
}

#[test]
fn motors_reach_target_within_001_rad_in_under_1_s() {
    let cfg = config();
    let mut w = World::new(&cfg, 3);
    for t in [
        JointTargets {
            yaw: 0.5,
            pitch: 0.3,
        },
        JointTargets {
            yaw: -1.0,
            pitch: -0.3,
        },
        JointTargets {
            yaw: 1.4,
            pitch: 0.6,
        },
        JointTargets {
            yaw: 0.1,
            pitch: 0.0,
        },
    ] {
        let secs = time_to_reach(&mut w, t, 0.01).expect("motor never reached its target");
        assert!(secs < 1.0, "took {secs} s to reach {t:?}");
        // And it stays there.
        for _ in 0..5 {
            let i = w.step(t);
            assert!((i.yaw - t.yaw).abs() < 0.01 && (i.pitch - t.pitch).abs() < 0.01);
        }
    }
}

#[test]
fn limit_exceeded_is_flagged_and_target_clamped() {
    let mut w = World::new(&config(), 4);
    let i = w
        .step(JointTargets {
            yaw: 1.5,
            pitch: 0.0,
        })
        .clone();
    assert_eq!(i.limit, Some(marta_vocab::JointLimit::YawHigh));
    assert_eq!(i.targets.yaw, 1.4);
    let i = w
        .step(JointTargets {
            yaw: 0.0,
            pitch: -0.41,
        })
        .clone();
    assert_eq!(i.limit, Some(marta_vocab::JointLimit::PitchLow));
    assert_eq!(i.targets.pitch, -0.4);
    let i = w
        .step(JointTargets {
            yaw: 1.4,
            pitch: 0.6,
        })
        .clone();
    assert_eq!(i.limit, None, "the limits themselves are allowed");
}

#[test]
fn fall_is_detected_after_a_shove_and_not_before() {
    let mut w = World::new(&config(), 5);
    for _ in 0..10 {
        assert!(
            !w.step(JointTargets {
                yaw: 0.0,
                pitch: 0.2
            })
            .fell
        );
    }
    w.shove_shoulders(rapier3d::math::Vec3::new(-40.0, 0.0, 0.0));
    let fell = (0..20).any(|_| {
        w.step(JointTargets {
            yaw: 0.0,
            pitch: 0.2,
        })
        .fell
    });
    assert!(fell, "tilt {}", w.torso_tilt());
}

#[test]
fn physics_is_bit_identical_across_runs_with_the_same_seed() {
    let run = |seed| {
        let mut w = World::new(&config(), seed);
        let mut trace = Vec::new();
        for k in 0..300 {
            let t = JointTargets {
                yaw: ((k / 10) as f32 * 0.3).sin(),
                pitch: 0.3 * ((k / 7) as f32).cos(),
            };
            let i = w.step(t);
            let p = i.camera;
            trace.extend(
                [
                    i.yaw,
                    i.pitch,
                    p.translation.x,
                    p.translation.y,
                    p.translation.z,
                    p.rotation.x,
                    p.rotation.w,
                    i.pioneer.x,
                    i.pioneer.y,
                    i.pioneer.heading,
                ]
                .map(f32::to_bits),
            );
        }
        trace
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

#[test]
fn reset_with_a_seed_replays_the_episode() {
    let mut w = World::new(&config(), 8);
    let path = |w: &mut World| -> Vec<_> {
        let t = JointTargets {
            yaw: 0.2,
            pitch: 0.1,
        };
        (0..50).map(|_| w.step(t).pioneer).collect()
    };
    let first = path(&mut w);
    w.reset(8);
    assert_eq!(first, path(&mut w));
}

#[test]
fn pioneer_stays_in_the_arena_and_never_overlaps_a_block_over_10000_steps() {
    use rapier3d::math::Pose;
    use rapier3d::parry::query::intersection_test;
    use rapier3d::parry::shape::Cuboid;
    let mut cfg = config();
    cfg.world.pioneer.speed = 0.3;
    let mut w = World::new(&cfg, 21);
    let half = cfg.world.arena_size / 2.0;
    let [cx, cy] = cfg.world.arena_center;
    let body = Cuboid::new(pioneer_half_extents());
    let blocks = w.info().blocks.clone();
    assert!(!blocks.is_empty());
    let mut travelled = 0.0;
    let mut last = (w.info().pioneer.x, w.info().pioneer.y);
    for _ in 0..10_000 {
        let p = w
            .step(JointTargets {
                yaw: 0.0,
                pitch: 0.2,
            })
            .pioneer;
        travelled += (p.x - last.0).hypot(p.y - last.1);
        last = (p.x, p.y);
        let pose: Pose = p.pose();
        // Every corner of the footprint lies inside the walls.
        for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let c = pose.transform_point(rapier3d::math::Vec3::new(
                sx * body.half_extents.x,
                sy * body.half_extents.y,
                0.0,
            ));
            assert!(
                (c.x - cx).abs() < half && (c.y - cy).abs() < half,
                "corner {c:?} left the arena"
            );
        }
        for b in &blocks {
            let hit = intersection_test(&pose, &body, &b.pose, &Cuboid::new(b.half_extents))
                .map(|i| i.intersecting)
                .unwrap();
            assert!(!hit, "pioneer {p:?} overlaps block {}", b.index);
        }
    }
    // It really wandered: 10,000 steps at 0.3 m/s is 600 m of commanded motion.
    assert!(travelled > 100.0, "travelled only {travelled} m");
    let _ = object_id::PIONEER;
}

#[test]
fn a_jittered_start_differs_by_seed_within_its_bounds_and_repeats_by_seed() {
    let mut cfg = config();
    cfg.world.pioneer.start = Some([0.8, 0.0, 1.2]);
    cfg.world.pioneer.jitter = Some([0.1, 15.0]);
    let start = |cfg: &SimConfig, seed: u64| {
        let mut w = World::new(cfg, 0);
        w.reset(seed).pioneer
    };
    let (a, b) = (start(&cfg, 11), start(&cfg, 12));
    assert_ne!((a.x, a.y, a.heading), (b.x, b.y, b.heading), "{a:?} {b:?}");
    for p in [a, b] {
        assert!((p.x - 0.8).abs() <= 0.1 + 1e-6, "{p:?}");
        assert!(p.y.abs() <= 0.1 + 1e-6, "{p:?}");
        assert!(
            (p.heading - 1.2).abs() <= 15f32.to_radians() + 1e-5,
            "{p:?}"
        );
    }
    assert_eq!(start(&cfg, 11), a, "the same seed gives the same start");
    // Without jitter the start is the configured pose, whatever the seed.
    cfg.world.pioneer.jitter = None;
    let fixed = start(&cfg, 11);
    assert_eq!((fixed.x, fixed.y, fixed.heading), (0.8, 0.0, 1.2));
}

#[test]
fn a_head_pitched_down_past_fall_pitch_is_a_fall_and_not_before() {
    let mut cfg = config();
    cfg.world.marta.pitch_limits = [-0.4, 0.8];
    cfg.world.marta.fall_pitch = 0.6;
    let mut w = World::new(&cfg, 6);
    let mut pitch = 0.0;
    while pitch < 0.55 {
        pitch += 0.1;
        let i = w.step(JointTargets { yaw: 0.0, pitch });
        assert!(!i.fell, "pitch {} is not past 0.6", i.pitch);
    }
    let i = w.step(JointTargets {
        yaw: 0.0,
        pitch: 0.7,
    });
    assert!(i.pitch > 0.6 && i.fell, "pitch {}", i.pitch);
    // By default no pitch is a fall.
    let mut w = World::new(&config(), 6);
    let i = w.step(JointTargets {
        yaw: 0.0,
        pitch: 0.6,
    });
    assert!(!i.fell);
}
