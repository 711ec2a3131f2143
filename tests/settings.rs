//! The readings the paper leaves open, as settings: each changes behaviour as the
//! model describes, and the colour goal matches the Pioneer as rendered.

#![allow(clippy::unwrap_used)]

use marta_app::store::config::{Override, StageConfig};
use marta_e2e::repo;
use marta_sim::{JointTargets, Renderer, World, object_id};

fn stage3() -> StageConfig {
    StageConfig::load(&repo("configs/stage3.toml")).unwrap()
}

/// The mean colour of the Pioneer's visible pixels, standing at `start`.
fn pioneer_as_rendered(cfg: &StageConfig, start: [f32; 3]) -> [f64; 3] {
    let mut cfg = cfg.clone();
    cfg.world.pioneer.start = Some(start);
    cfg.world.pioneer.speed = 0.0;
    let sim = cfg.sim();
    let mut world = World::new(&sim, 1);
    let mut renderer = Renderer::new(&sim.camera, &sim.render).unwrap();
    let info = world
        .step(JointTargets {
            yaw: 0.0,
            pitch: sim.world.marta.start_pitch,
        })
        .clone();
    let mut scene = Vec::new();
    world.scene(&mut scene);
    let frame = renderer.render(&scene, &info.camera).unwrap();
    let (mut sum, mut n) = ([0f64; 3], 0u32);
    for (i, _) in frame
        .ids
        .iter()
        .enumerate()
        .filter(|(_, id)| **id == object_id::PIONEER)
    {
        for (k, s) in sum.iter_mut().enumerate() {
            *s += f64::from(frame.rgb[3 * i + k]);
        }
        n += 1;
    }
    assert!(n > 50, "the Pioneer at {start:?} covers {n} pixels");
    sum.map(|s| s / f64::from(n))
}

#[test]
fn the_colour_goal_lies_within_the_first_band_of_the_pioneer_as_rendered() {
    let cfg = stage3();
    let goal = cfg.cognition.goal_color;
    let band = f64::from(cfg.attention.bands[0]);
    // Straight ahead, near to far, seen from the side, the back and at a slant.
    for x in [0.8, 1.5, 3.0] {
        for heading in [0.0, std::f32::consts::FRAC_PI_2, 3.0] {
            let mean = pioneer_as_rendered(&cfg, [x, 0.0, heading]);
            let e = (0..3)
                .map(|k| (mean[k] - f64::from(goal[k])).abs() / 255.0)
                .fold(0.0, f64::max);
            assert!(
                e < band,
                "at {x} m, heading {heading}, the Pioneer renders as {mean:.1?}; the goal {goal:?} is {e:.3} away (band {band})"
            );
        }
    }
}

#[test]
fn an_override_sets_a_key_in_every_stage_or_in_one() {
    let all = Override::parse("cognition.limits=clamp").unwrap();
    let one = Override::parse("stage1.camera.fov_deg=60").unwrap();
    let s1 =
        StageConfig::load_with(&repo("configs/stage1.toml"), &[all.clone(), one.clone()]).unwrap();
    let s3 = StageConfig::load_with(&repo("configs/stage3.toml"), &[all, one]).unwrap();
    assert_eq!(s1.cognition.limits, marta_cognition::LimitRule::Clamp);
    assert_eq!(s3.cognition.limits, marta_cognition::LimitRule::Clamp);
    assert_eq!(s1.camera.fov_deg, 60.0);
    assert_eq!(s3.camera.fov_deg, stage3().camera.fov_deg);
}

#[test]
fn a_bad_override_names_its_key() {
    for (text, names) in [
        ("cognition.curiosity_mod=off", "curiosity_mod"),
        ("cognition.curiosity_mode=sometimes", "curiosity_mode"),
        ("attention.top_down_gain=-1", "attention.top_down_gain"),
        ("camera", "camera"),
    ] {
        let e = Override::parse(text).unwrap_err().to_string();
        assert!(e.contains(names), "{text}: {e}");
    }
}
