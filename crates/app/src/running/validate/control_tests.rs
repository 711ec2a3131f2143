//! The controls and the gaze measures on hand-placed scenes and on cheap scenarios:
//! the sign conventions, the controls' decisions, and their known answers.

use super::*;
use marta_vocab::Region;

/// A camera pose `[x, y, z, quaternion]` at height `z` with yaw (about z, left) and
/// pitch (about y, down).
fn camera(z: f32, yaw: f32, pitch: f32) -> [f32; 7] {
    let (sy, cy) = (yaw / 2.0).sin_cos();
    let (sp, cp) = (pitch / 2.0).sin_cos();
    // q = q_yaw · q_pitch.
    [0.0, 0.0, z, -sy * sp, cy * sp, sy * cp, cy * cp]
}

/// A view with the head at `yaw` (level) and the Pioneer 3 m away at `bearing`.
fn view(yaw: f32, bearing: f32) -> View {
    View {
        camera: camera(0.58, yaw, 0.0),
        pioneer: [3.0 * bearing.cos(), 3.0 * bearing.sin(), 0.0],
        yaw,
        pitch: 0.0,
    }
}

/// The `turn_toward` of an episode that sees `views` (the stage-3 half view, 30°).
fn turn_toward(views: &[View]) -> f64 {
    let mut t = Tracker::new(30f64.to_radians());
    for v in views {
        t.observe(v, None, None);
    }
    t.finish().turn_toward
}

/// A stage file of the repository, as validation runs it.
fn stage(name: &str) -> StageConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs")
        .join(name);
    validation_config(&StageConfig::load(&path).expect("a shipped stage file loads"))
}

/// A frame-free view of a world's state.
fn view_of(info: &marta_sim::StepInfo) -> View {
    View {
        camera: info.camera_array(),
        pioneer: [info.pioneer.x, info.pioneer.y, info.pioneer.heading],
        yaw: info.yaw,
        pitch: info.pitch,
    }
}

#[test]
fn a_pioneer_on_the_left_and_a_turn_to_the_left_give_a_positive_turn_toward() {
    let cfg = stage("stage3.toml");
    let mut world = marta_sim::World::new(&cfg.sim(), 0);
    world.reset(1);
    // 1.5 m ahead and 1.5 m to the left: a bearing of +45°, outside the 30° half view.
    world.place_pioneer(1.5, 1.5, 0.0);
    let start = view_of(world.info());
    let (b, _) = bearing(&start.camera, &start.pioneer);
    assert!(
        (b.to_degrees() - 45.0).abs() < 2.0,
        "left is a positive bearing: {b}"
    );
    let centre = pioneer_centre(&start.pioneer);
    let before = gaze_error(&start.camera, centre);
    // The tracker turns left (action 3, yaw +step); the averter right (action 2).
    let tracker = Control::new(Aim::Toward, &cfg).decide(&start, Region::Centre);
    let averter = Control::new(Aim::Away, &cfg).decide(&start, Region::Centre);
    assert_eq!((tracker.get(), averter.get()), (3, 2));
    // A positive yaw target turns the head left and brings the gaze onto it.
    let mut views = vec![start];
    for k in 1..=6 {
        let yaw = start.yaw + 0.1 * k as f32;
        views.push(view_of(
            world.step(marta_sim::JointTargets { yaw, pitch: 0.0 }),
        ));
    }
    let last = views[views.len() - 1];
    assert!(last.yaw > 0.5, "positive yaw turns left: {}", last.yaw);
    assert!(gaze_error(&last.camera, centre) < before - 0.4);
    let (heading, _) = crate::running::truth::axis_angles(&last.camera);
    assert!((heading - f64::from(last.yaw)).abs() < 0.05, "{heading}");
    let toward = turn_toward(&views);
    assert!(toward > 0.1, "turning toward it is positive: {toward}");
}

#[test]
fn turn_toward_credits_a_head_that_follows_the_pioneer_back_into_view() {
    // The bug: `turn_toward` was the yaw at the episode's last step minus the yaw when
    // the Pioneer first left the start view. A head that followed it out to 50° and
    // back to the front, as the tracker does in 3B, scored about −0.5 rad.
    let deg = |d: f32| d.to_radians();
    let out_and_back: Vec<f32> = (0..=50)
        .chain((0..50).rev())
        .map(|d| deg(d as f32))
        .collect();
    let follows: Vec<View> = out_and_back.iter().map(|&b| view(b, b)).collect();
    let toward = turn_toward(&follows);
    assert!(toward > 0.6, "following it out and back: {toward}");
    // Turned the other way while it is out, the measure is negative; a still head
    // gives nothing.
    let averts: Vec<View> = out_and_back.iter().map(|&b| view(-b, b)).collect();
    assert!(turn_toward(&averts) < -0.6);
    let still: Vec<View> = out_and_back.iter().map(|&b| view(0.0, b)).collect();
    assert!(turn_toward(&still).abs() < 1e-9);
    // It never left the start view: no value.
    assert!(turn_toward(&[view(0.0, 0.1), view(0.1, 0.2)]).is_nan());
}

/// A shipped scenario cut to `episodes` of at most `steps`, with its stage.
fn cheap(name: &str, episodes: u32, steps: u32) -> (Scenario, StageConfig) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/validate")
        .join(name);
    let (mut s, mut stage) = load_scenario(&path, None).expect("a shipped scenario loads");
    (s.episodes, s.max_steps) = (episodes, steps);
    (stage.training.episodes, stage.cognition.max_steps) = (episodes, steps);
    (s, stage)
}

/// The means of `measures` over a control's episodes on a cheap scenario.
fn control_means(
    name: &str,
    (episodes, steps): (u32, u32),
    policy: Policy,
    measures: &[Measure],
) -> Vec<f64> {
    let (s, stage) = cheap(name, episodes, steps);
    // A control that asked for a target beyond a joint limit is an error here.
    let sample = run_policy(&s, &stage, policy, None).expect("the control runs");
    assert_eq!(sample.episodes.len(), episodes as usize);
    measures
        .iter()
        .map(|&m| sample.mean(m).map_or(f64::NAN, |i| i.mean))
        .collect()
}

#[test]
fn the_tracker_finds_and_keeps_the_pioneer_and_the_averter_never_has_it_in_2b() {
    let measures = [Measure::Found, Measure::InCone, Measure::Steps];
    let t = control_means("2B.toml", (2, 60), Policy::Tracker, &measures);
    assert!(t[0] == 1.0 && t[1] > 0.6 && t[2] == 60.0, "tracker: {t:?}");
    let a = control_means("2B.toml", (2, 60), Policy::Averter, &measures);
    assert!(a[0] == 0.0 && a[1] == 0.0, "averter: {a:?}");
}

#[test]
fn the_tracker_follows_the_pioneer_out_of_view_in_1c_and_the_averter_does_not() {
    let measures = [Measure::Follow, Measure::InCone];
    let t = control_means("1C.toml", (2, 60), Policy::Tracker, &measures);
    assert!(t[0] > 0.8 && t[1] > 0.6, "tracker: {t:?}");
    let a = control_means("1C.toml", (2, 60), Policy::Averter, &measures);
    assert!(a[0] < 0.05 && a[1] < 0.05, "averter: {a:?}");
}

#[test]
fn the_tracker_turns_toward_the_pioneer_in_3b_and_the_averter_away() {
    let t = control_means("3B.toml", (2, 120), Policy::Tracker, &[Measure::TurnToward]);
    assert!(t[0] >= 0.1, "tracker: {t:?}");
    let a = control_means("3B.toml", (2, 120), Policy::Averter, &[Measure::TurnToward]);
    assert!(a[0] < 0.0, "averter: {a:?}");
}

#[test]
fn the_fovea_goes_onto_the_pioneer_for_the_tracker_and_off_it_for_the_averter() {
    let cfg = stage("stage2.toml");
    // Straight ahead and level with the camera: the centre of the image, where no
    // head step helps either control by a clear margin.
    let ahead = View {
        pioneer: [3.0, 0.0, 0.0],
        camera: [0.0, 0.0, 0.1185, 0.0, 0.0, 0.0, 1.0],
        yaw: 0.0,
        pitch: 0.0,
    };
    let mut tracker = Control::new(Aim::Toward, &cfg);
    assert_eq!(tracker.decide(&ahead, Region::TopLeft).get(), 10);
    assert_eq!(tracker.decide(&ahead, Region::Centre), ActionId::STAY);
    assert_eq!(Region::of(2, 13), Region::TopRight);
    // The averter turns away first; the fovea moves off only once no step helps.
    let mut averter = Control::new(Aim::Away, &cfg);
    assert!(matches!(
        averter.decide(&ahead, Region::Centre).get(),
        2..=5
    ));
    // With every head step beyond a joint limit, the averter moves the fovea to the
    // quadrant across from the Pioneer's (bottom right, of the centre's cell (8, 8)).
    let mut pinned = cfg.clone();
    pinned.world.marta.yaw_limits = [0.0, 0.0];
    pinned.world.marta.pitch_limits = [0.0, 0.0];
    let mut averter = Control::new(Aim::Away, &pinned);
    assert_eq!(averter.decide(&ahead, Region::Centre).get(), 6);
    assert_eq!(averter.decide(&ahead, Region::TopLeft), ActionId::STAY);
}

#[test]
fn a_control_never_commands_a_target_past_a_joint_limit() {
    let cfg = stage("stage2.toml");
    let [_, high] = cfg.world.marta.yaw_limits;
    // The head one step short of the yaw limit, the Pioneer far to the left of it.
    let near = high - 0.02;
    let mut v = view(near, near + 1.0);
    v.pitch = 0.0;
    let mut tracker = Control::new(Aim::Toward, &cfg);
    let first = tracker.decide(&v, Region::Centre);
    assert_ne!(first.get(), 3, "a step left would pass {high}");
    // The commanded target, not the measured angle, is what the limit is checked on:
    // a measured yaw that lags the target does not let the next step through.
    v.yaw = near - 0.04;
    for _ in 0..5 {
        assert_ne!(tracker.decide(&v, Region::Centre).get(), 3);
    }
}

/// Under the authors' mechanics a head pitched down past `fall_pitch` falls: a control
/// keeps above it, as above a joint limit.
#[test]
fn a_control_never_pitches_down_past_the_fall_pitch() {
    let mut cfg = stage("stage2.toml");
    cfg.world.marta.pitch_limits = [-0.4, 0.8];
    cfg.world.marta.fall_pitch = 0.04;
    // The Pioneer close below the axis: the tracker would look down.
    let mut v = view(0.0, 0.0);
    v.pioneer = [0.6, 0.0, 0.0];
    let mut tracker = Control::new(Aim::Toward, &cfg);
    assert_ne!(
        tracker.decide(&v, Region::Centre).get(),
        5,
        "a step down would fall"
    );
    cfg.world.marta.fall_pitch = f32::INFINITY;
    let mut tracker = Control::new(Aim::Toward, &cfg);
    assert_eq!(tracker.decide(&v, Region::Centre).get(), 5);
}

#[test]
fn every_scenario_declares_an_outcome_for_each_control_and_bad_declarations_are_named() {
    for exp in ["1A", "1B", "1C", "2A", "2B", "2C", "3A", "3B"] {
        let (s, _) = cheap(&format!("{exp}.toml"), 1, 1);
        for p in Policy::CONTROLS {
            assert!(s.controls.iter().any(|e| e.of(p).is_some()), "{exp}: {p:?}");
        }
    }
    // An absence is shown by the tracker failing its bar.
    let (s, stage) = cheap("1C.toml", 1, 1);
    assert_eq!(s.controls[0].tracker, Some(Outcome::Fail));
    let key = |s: &Scenario| s.check(stage.stage).map_err(|e| e.key);
    let mut bad = s.clone();
    bad.controls[0].measure = Measure::Steps;
    assert_eq!(key(&bad), Err("controls[0].measure".into()), "not judged");
    let mut bad = s.clone();
    bad.controls.push(s.controls[0].clone());
    assert_eq!(key(&bad), Err("controls[1].measure".into()), "twice");
    let mut bad = s.clone();
    (bad.controls[0].tracker, bad.controls[0].averter) = (None, None);
    assert_eq!(key(&bad), Err("controls[0].tracker".into()));
    let mut bad = s;
    bad.controls[0].reason = "".into();
    assert_eq!(key(&bad), Err("controls[0].reason".into()));
}

/// A sample of `policy` whose `found` is 1 in `hits` of 10 episodes.
fn found(policy: Policy, hits: usize) -> Sample {
    let episodes = (0..10)
        .map(|i| Episode {
            found: if i < hits { 1.0 } else { 0.0 },
            unseen: 0.0,
            ..Episode::none()
        })
        .collect();
    Sample { policy, episodes }
}

#[test]
fn the_controls_are_judged_on_the_threshold_and_shown_beside_the_verdict() {
    let (s, _) = cheap("2B.toml", 10, 1);
    let others = |tracker: usize, averter: usize| {
        vec![
            found(Policy::Random, 3),
            found(Policy::Still, 0),
            found(Policy::Tracker, tracker),
            found(Policy::Averter, averter),
        ]
    };
    let v = Verdict::judge(s.clone(), found(Policy::Learned, 0), others(10, 0));
    assert!(!v.pass, "the learned memory's verdict is its own");
    assert!(v.controls_as_declared(), "{:?}", v.controls);
    let t = table(std::slice::from_ref(&v));
    for text in [
        "tracker (control, reads ground truth)",
        "averter (control, reads ground truth)",
        "| tracker passes ✓, averter fails ✓ |",
        "- 2B controls ✓: tracker passes `found` ✓, averter fails `found` ✓",
    ] {
        assert!(t.contains(text), "{text}: {t}");
    }
    let row = VerdictRow::from(&v);
    assert!((row.tracker - 1.0).abs() < 1e-9 && row.averter.abs() < 1e-9);
    assert!(row.controls_as_declared);
    // An averter that finds it in 6 of 10 passes the bar it was declared to fail.
    let v = Verdict::judge(s, found(Policy::Learned, 10), others(10, 6));
    assert!(v.pass && !v.controls_as_declared());
    assert!(table(&[v]).contains("averter passes ✗ (declared: fails)"));
}

#[test]
fn a_validation_csv_written_before_the_controls_still_reads() {
    let dir = std::env::temp_dir().join(format!("marta-old-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let path = dir.join("validation.csv");
    let old = "experiment,judged,learned,random,still,unseen,difference,pass\n2B,found ≥ 0.5,0.0,0.25,0.0,0.0,,false\n";
    std::fs::write(&path, old).expect("the old table is written");
    let rows = read_rows(&path).expect("an old table reads");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(rows.len(), 1);
    assert!(rows[0].tracker.is_nan() && rows[0].averter.is_nan());
    assert!(rows[0].controls.is_empty() && !rows[0].controls_as_declared);
}

#[test]
fn the_still_head_sees_the_pioneer_come_out_from_behind_the_screen_in_its_cone_in_4a() {
    // The screen stands straight ahead and the Pioneer comes out 17° to the right,
    // inside the 30° cone: holding still reacquires every reappearance.
    let still = control_means("4A.toml", (2, 60), Policy::Still, &[Measure::Reacquired]);
    assert_eq!(still[0], 1.0, "still: {still:?}");
    let t = control_means("4A.toml", (2, 60), Policy::Tracker, &[Measure::Reacquired]);
    assert_eq!(t[0], 1.0, "tracker: {t:?}");
    let a = control_means("4A.toml", (2, 60), Policy::Averter, &[Measure::Reacquired]);
    assert_eq!(a[0], 0.0, "averter: {a:?}");
}

#[test]
fn the_tracker_keeps_the_winner_on_the_screen_while_it_hides_the_pioneer_in_4b() {
    let t = control_means("4B.toml", (2, 60), Policy::Tracker, &[Measure::Search]);
    assert!(t[0] >= 5.0, "tracker: {t:?}");
}

#[test]
fn a_screen_hides_the_pioneer_behind_it_and_not_beside_it() {
    let cfg = stage("stage4.toml");
    let mut world = marta_sim::World::new(&cfg.sim(), 0);
    world.reset(1);
    world.place_pioneer(2.2, 0.0, 0.0);
    world.step(marta_sim::JointTargets::default());
    assert!(world.info().pioneer_hidden, "straight behind the screen");
    world.place_pioneer(2.2, -1.2, 0.0);
    world.step(marta_sim::JointTargets::default());
    assert!(!world.info().pioneer_hidden, "beside its shadow");
    assert!(
        world.info().pioneer_in_gaze,
        "28° to the right, inside the 30° cone"
    );
}
