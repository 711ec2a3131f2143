//! `marta validate`: the paper's eight validation experiments, measured from the gaze.
//!
//! Each experiment runs its episodes (100, at most 500 steps each) with the trained
//! memory in test mode (ε = 0, curiosity off, no learning, no stored rows), in
//! lockstep, on a scenario whose Pioneer start is jittered per episode from the
//! episode's seed. From the simulator's ground truth, which the agent never sees, it
//! measures per episode:
//!
//! - the **gaze error**, the angle between the camera's axis and the direction to the
//!   Pioneer's centre, and whether the Pioneer is **in the gaze cone** (the error
//!   within half the field of view);
//! - **on-target**, whether the winner's 16×16 cell lies on the Pioneer in the id mask;
//! - whether the Pioneer is **in the start view** (its bearing from Marta within half
//!   the field of view of the start pose, yaw 0), and the measures before and after it
//!   first left that view;
//! - **synchrony** (the share of judged steps whose actuator reward term is +1), the
//!   steps and the world's reward, and the share of steps on states the memory had
//!   never seen.
//!
//! Every experiment also runs the random policy, the still policy (always action 1, a
//! reference), two controls that read the ground truth (the tracker turns the gaze
//! onto the Pioneer, the averter away from it) and, where a scenario compares stages,
//! the earlier stages' memories, on the same scenario and episode seeds. A scenario
//! file declares, before they run, which side of each judged threshold the controls
//! should come out on; the table shows whether they did. A scenario file names its judged measures,
//! each with a threshold and its reason, written before any trained memory was
//! validated; a criterion holds when the mean lies on the expected side of its
//! threshold and every comparison it names has a 95% bootstrap interval of the paired
//! difference that excludes zero in the expected direction. An experiment is "as
//! expected" when all its criteria hold.

mod control;
mod experiments;
mod judge;
mod measure;
mod scenario;
mod table;

pub use control::*;
pub use experiments::*;
pub use judge::*;
pub use measure::*;
pub use scenario::*;
pub use table::*;

use crate::running::truth::{Cell, bearing, gaze_error, pioneer_centre, winner_cell};
use crate::store::InputError;
use crate::store::bootstrap::{self, Interval};
use crate::store::config::{ConfigError, StageConfig};
use crate::store::write_atomic;
use crate::store::{IoContext, Result};
use marta_cognition::Memory;
use marta_cognition::{ActionId, Mode};
use marta_sim::InvalidValue;
use marta_vocab::Stage;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The scenario folder of `marta validate`, `marta report` and `marta study` by
/// default.
pub const SCENARIOS: &str = "configs/validate";

/// The distance from which the Pioneer counts as far, metres.
pub const FAR_METRES: f32 = 2.0;
/// The steps from the start within which attention should reach the Pioneer (1A).
pub const EARLY_STEPS: u32 = 20;
/// The seed of every bootstrap interval of a verdict.
const BOOTSTRAP_SEED: u64 = 0xB007_5712;

#[cfg(test)]
mod control_tests;
#[cfg(test)]
mod tests {
    use super::*;

    fn criterion(at_least: Option<f64>, at_most: Option<f64>, against: Vec<Baseline>) -> Criterion {
        Criterion {
            measure: Measure::OnTarget,
            at_least,
            at_most,
            against,
            versus: None,
            reason: "a test".into(),
        }
    }

    /// A sample whose on-target values are `centre` ± a fixed spread, paired by index.
    fn sample(policy: Policy, centre: f64) -> Sample {
        let episodes = (0..40)
            .map(|i| Episode {
                on_target: centre + 0.05 * f64::from((i % 5) as u8) - 0.1,
                on_target_after_left: 0.1,
                ..Episode::none()
            })
            .collect();
        Sample { policy, episodes }
    }

    fn holds(c: &Criterion, learned: f64, random: f64) -> bool {
        Check::judge(
            c,
            &sample(Policy::Learned, learned),
            &[sample(Policy::Random, random)],
        )
        .holds
    }

    #[test]
    fn a_criterion_needs_its_threshold_and_an_interval_clear_of_zero() {
        let c = criterion(Some(0.3), None, vec![Baseline::Random]);
        assert!(holds(&c, 0.5, 0.2));
        assert!(!holds(&c, 0.5, 0.5), "no difference from the random policy");
        assert!(!holds(&c, 0.25, 0.0), "under the threshold");
        let check = Check::judge(
            &c,
            &sample(Policy::Learned, 0.5),
            &[sample(Policy::Random, 0.2)],
        );
        let d = check.comparisons[0].difference.unwrap();
        assert!((d.mean - 0.3).abs() < 1e-9 && d.low > 0.0, "{d:?}");
        // Without the baseline's episodes the comparison cannot hold.
        assert!(!Check::judge(&c, &sample(Policy::Learned, 0.5), &[]).holds);
        // A threshold alone is judged on the mean.
        let alone = criterion(Some(0.3), None, vec![]);
        assert!(Check::judge(&alone, &sample(Policy::Learned, 0.35), &[]).holds);
        assert!(!Check::judge(&alone, &sample(Policy::Learned, 0.29), &[]).holds);
    }

    #[test]
    fn an_at_most_criterion_expects_less_than_its_baseline() {
        let c = criterion(None, Some(0.3), vec![Baseline::Random]);
        assert!(holds(&c, 0.1, 0.4));
        assert!(!holds(&c, 0.1, 0.1), "the random policy follows as little");
        assert!(!holds(&c, 0.35, 0.9), "over the threshold");
    }

    #[test]
    fn a_versus_criterion_pairs_two_measures_of_the_same_episodes_and_skips_gaps() {
        let mut c = criterion(Some(0.2), None, vec![]);
        c.versus = Some(Measure::OnTargetAfterLeft);
        let mut learned = sample(Policy::Learned, 0.5);
        // Episodes where the Pioneer never left give no pair and are left out.
        learned.episodes[0].on_target_after_left = f64::NAN;
        let check = Check::judge(&c, &learned, &[]);
        assert!(check.holds, "{check:?}");
        assert_eq!(check.comparisons[0].against, "on_target_after_left");
        learned
            .episodes
            .iter_mut()
            .for_each(|e| e.on_target_after_left = 0.9);
        assert!(!Check::judge(&c, &learned, &[]).holds);
    }

    /// Experiment `X`, 40 episodes of a fixed Pioneer, judged on `c` alone.
    fn scenario_judging(c: Criterion) -> Scenario {
        Scenario {
            experiment: "X".into(),
            stage: "s.toml".into(),
            episodes: 40,
            max_steps: 10,
            pioneer: ScenarioPioneer {
                start: [0.0; 3],
                speed: 0.0,
                jitter: None,
                route: None,
            },
            judge: vec![c],
            controls: Vec::new(),
        }
    }

    #[test]
    fn an_experiment_is_as_expected_only_when_every_criterion_holds() {
        let mut scenario = scenario_judging(criterion(Some(0.3), None, vec![Baseline::Random]));
        let others = || vec![sample(Policy::Random, 0.2), sample(Policy::Still, 0.0)];
        let v = Verdict::judge(scenario.clone(), sample(Policy::Learned, 0.5), others());
        assert!(v.pass);
        let row = VerdictRow::from(&v);
        assert!((row.learned - 0.5).abs() < 1e-9 && (row.random - 0.2).abs() < 1e-9);
        assert!(row.still.abs() < 1e-9, "{row:?}");
        scenario.judge.push(criterion(
            Some(0.3),
            None,
            vec![Baseline::Earlier(Stage::One)],
        ));
        let v = Verdict::judge(scenario, sample(Policy::Learned, 0.5), others());
        assert!(!v.pass, "the stage-1 memory did not run");
        let t = table(&[v]);
        for column in [
            "judged on",
            "threshold",
            "random",
            "stage 1 memory",
            "still (reference)",
            "unseen",
            "difference [95%]",
            "verdict",
        ] {
            assert!(t.contains(column), "{column}: {t}");
        }
    }

    #[test]
    fn a_failing_experiment_says_how_the_learned_memorys_episodes_ended_and_what_it_did() {
        let scenario = scenario_judging(criterion(Some(0.9), None, vec![]));
        let mut learned = sample(Policy::Learned, 0.5);
        for (i, e) in learned.episodes.iter_mut().enumerate() {
            let limit = i % 4 != 0;
            e.end = Some(if limit {
                marta_vocab::EpisodeEnd::JointLimit
            } else {
                marta_vocab::EpisodeEnd::MaxSteps
            });
            e.last_action = Some(if limit { 2 } else { 1 });
            e.actions[1] = 3;
            e.actions[5] = 1;
        }
        let v = Verdict::judge(scenario, learned, vec![sample(Policy::Random, 0.2)]);
        assert!(!v.pass);
        let t = table(&[v]);
        assert!(
            t.contains("- X: of 40 episodes, 30 joint-limit, 10 max-steps; before a failure: 30 a2; most taken: a2 75%, a6 25%."),
            "{t}"
        );
    }

    /// A camera pose `[x, y, z, quaternion]` at `z` with yaw (about z, left) and pitch
    /// (about y, down).
    fn camera(z: f32, yaw: f32, pitch: f32) -> [f32; 7] {
        let (sy, cy) = (yaw / 2.0).sin_cos();
        let (sp, cp) = (pitch / 2.0).sin_cos();
        // q = q_yaw · q_pitch.
        [0.0, 0.0, z, -sy * sp, cy * sp, sy * cp, cy * cp]
    }

    #[test]
    fn the_gaze_error_is_the_angle_between_the_axis_and_the_pioneer() {
        let deg = |r: f64| r.to_degrees();
        // Straight ahead, 45° to the left at the camera's height.
        let c = camera(0.5, 0.0, 0.0);
        assert!((deg(gaze_error(&c, [1.0, 1.0, 0.5])) - 45.0).abs() < 1e-4);
        // Turned 45° left, the same point lies on the axis.
        let c = camera(0.5, std::f32::consts::FRAC_PI_4, 0.0);
        assert!(deg(gaze_error(&c, [1.0, 1.0, 0.5])).abs() < 1e-3);
        // Looking 30° down onto a point 30° below: on the axis; level: 30° off.
        let below = [1.0, 0.0, 0.5 - (30f64).to_radians().tan()];
        assert!(deg(gaze_error(&camera(0.5, 0.0, 30f32.to_radians()), below)).abs() < 1e-3);
        assert!((deg(gaze_error(&camera(0.5, 0.0, 0.0), below)) - 30.0).abs() < 1e-3);
        // Turned 90° left, a point on the right lies straight behind.
        let c = camera(0.5, std::f32::consts::FRAC_PI_2, 0.0);
        assert!((deg(gaze_error(&c, [0.0, -1.0, 0.5])) - 180.0).abs() < 1e-3);
        // The bearing and distance on the floor, from the camera.
        let (b, d) = bearing(&camera(0.5, 0.3, 0.2), &[1.0, -1.0, 0.0]);
        assert!((deg(b) + 45.0).abs() < 1e-4 && (d - 2f64.sqrt()).abs() < 1e-6);
    }

    fn scenario_file(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs/validate")
            .join(name)
    }

    #[test]
    fn a_scenario_jitters_the_pioneer_per_episode_within_its_bounds() {
        let (scenario, stage) = load_scenario(&scenario_file("1B.toml"), None).unwrap();
        let [x0, y0, h0] = scenario.pioneer.start;
        let [metres, degrees] = scenario.pioneer.jitter.unwrap();
        let cfg = validation_config(&stage);
        let start = |episode: u32| {
            let mut w = marta_sim::World::new(&cfg.sim(), 0);
            w.reset(crate::hosting::agent::world_seed(&cfg, episode))
                .pioneer
        };
        let (a, b) = (start(1), start(2));
        assert_ne!((a.x, a.y, a.heading), (b.x, b.y, b.heading));
        for p in [a, b] {
            assert!((p.x - x0).abs() <= metres + 1e-5, "{p:?}");
            assert!((p.y - y0).abs() <= metres + 1e-5, "{p:?}");
            assert!(
                (p.heading - h0).abs() <= degrees.to_radians() + 1e-5,
                "{p:?}"
            );
        }
        assert_eq!(start(1), a, "the same episode seed gives the same start");
    }

    #[test]
    fn every_scenario_file_is_valid_and_jittered() {
        for exp in ["1A", "1B", "1C", "2A", "2B", "2C", "3A", "3B"] {
            let (s, _) = load_scenario(&scenario_file(&format!("{exp}.toml")), None).unwrap();
            assert_eq!(s.experiment, exp);
            assert_eq!((s.episodes, s.max_steps), (100, 500));
            assert_eq!(s.pioneer.jitter, Some([0.1, 15.0]), "{exp}");
        }
    }

    #[test]
    fn a_bad_criterion_is_named_by_its_key() {
        let (mut s, stage) = load_scenario(&scenario_file("2A.toml"), None).unwrap();
        let key = |s: &Scenario| s.check(stage.stage).map_err(|e| e.key);
        s.judge[0].at_most = Some(1.0);
        assert_eq!(key(&s), Err("judge[0].at_least".into()));
        s.judge[0].at_most = None;
        s.judge[0].against = vec![Baseline::Earlier(Stage::Two)];
        assert_eq!(key(&s), Err("judge[0].against".into()));
        s.judge[0].against.clear();
        s.judge[0].reason = " ".into();
        assert_eq!(key(&s), Err("judge[0].reason".into()));
        s.judge.clear();
        assert_eq!(key(&s), Err("judge".into()));
    }
}
