//! Hand-computed checks of the cognitive system (docs/cognition.md): state encoding, Q updates, the ε schedule,
//! curiosity, every reward term, the episode's end, the action sets and the memory file.

#![allow(clippy::unwrap_used)]

use marta_cognition::Choice;
use marta_cognition::Region;
use marta_cognition::decision;
use marta_cognition::learning::q_update;
use marta_cognition::memory::{MemoryError, ProceduralMemory};
use marta_cognition::reward::{FeatureTolerance, actuator_on_winner, holds_goal, motor_on_winner};
use marta_cognition::state::encode;
use marta_cognition::*;
use marta_cognition::{ActionGroup, ActionId, Stage};
use rand::SeedableRng;
use rand::rngs::StdRng;

#[test]
fn state_encoding_by_hand() {
    let mut l = [0.0f32; 256];
    // 4×4 block (0, 0) holds a max of 0.9, block (1, 2) 0.6, block (3, 3) 0.2; the rest 0.1.
    for v in l.iter_mut() {
        *v = 0.1;
    }
    l[3] = 0.9; // row 0, col 3: block 0
    l[5 * 16 + 9] = 0.6; // row 5 → block row 1, col 9 → block col 2: block 6
    l[15 * 16 + 15] = 0.2; // block 15
    // Min-max: (v − 0.1) / 0.8 → block 0: 1.0, block 6: 0.625, block 15: 0.125, rest 0.
    assert_eq!(encode(&l), (1 << 0) | (1 << 6));
    // Exactly 0.5 after normalisation is not above the threshold.
    let mut l = [0.0f32; 256];
    l[0] = 1.0;
    l[255] = 0.5;
    assert_eq!(encode(&l), 1);
    // A flat map is state 0.
    assert_eq!(encode(&[0.3; 256]), 0);
}

#[test]
fn q_update_by_hand() {
    // Non-terminal: 0.5 + 0.9 (1 + 0.99·2 − 0.5) = 0.5 + 0.9·2.48 = 2.732.
    let mut q = 0.5;
    let v = q_update(&mut q, 1.0, Some(&[0.3, 2.0, -1.0]), 0.9, 0.99);
    assert!((v - 2.732).abs() < 1e-6 && q == v);
    // Terminal: no bootstrap: 0.5 + 0.9 (−10 − 0.5) = −8.95.
    let mut q = 0.5;
    q_update(&mut q, -10.0, None, 0.9, 0.99);
    assert!((q + 8.95).abs() < 1e-6);
}

#[test]
fn epsilon_schedule_first_middle_last() {
    assert_eq!(decision::epsilon(1, 200, 0.95, 0.0), 0.95);
    assert!((decision::epsilon(100, 200, 0.95, 0.0) - 0.95 * (1.0 - 99.0 / 199.0)).abs() < 1e-6);
    assert!((decision::epsilon(101, 201, 0.95, 0.0) - 0.475).abs() < 1e-6);
    assert_eq!(decision::epsilon(200, 200, 0.95, 0.0), 0.0);
}

#[test]
fn curiosity_activation_is_rounded_up_to_steps_of_0_2() {
    assert_eq!(decision::curiosity(10, 10), 1.0);
    assert_eq!(decision::curiosity(9, 10), 1.0);
    assert_eq!(decision::curiosity(8, 10), 0.8);
    assert_eq!(decision::curiosity(7, 10), 0.8);
    assert_eq!(decision::curiosity(1, 10), 0.2);
    assert_eq!(decision::curiosity(0, 10), 0.0);
    assert_eq!(decision::curiosity(4, 17), 0.4); // 0.235 → 0.4
    assert_eq!(decision::curiosity(17, 17), 1.0);
}

#[test]
fn curiosity_only_ever_picks_untried_actions() {
    let mut rng = StdRng::seed_from_u64(3);
    let row = [0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let tried = 0b10_0110_0011u32; // actions 0, 1, 5, 6, 9
    let mut curious = 0;
    for _ in 0..2000 {
        let (a, choice) = decision::decide(&row, 0.0, tried, true, &mut rng);
        match choice {
            Choice::Curious => {
                curious += 1;
                assert_eq!(tried & (1 << a), 0, "curiosity picked tried action {a}");
            }
            Choice::Exploit => assert_eq!(a, 1),
            Choice::Explore => panic!("ε is 0"),
        }
    }
    // 5 of 10 untried: activation 0.6.
    assert!((1080..1320).contains(&curious), "{curious} of 2000");
    // Nothing untried: curiosity never fires.
    for _ in 0..100 {
        assert_eq!(
            decision::decide(&row, 0.0, (1 << 10) - 1, true, &mut rng).1,
            Choice::Exploit
        );
    }
}

#[test]
fn greedy_ties_go_to_the_lowest_index() {
    assert_eq!(decision::greedy(&[1.0, 3.0, 3.0, 2.0]), 1);
}

#[test]
fn action_ids_and_groups_per_stage() {
    let ids = |st: Stage| st.action_ids().map(ActionId::get).collect::<Vec<_>>();
    assert_eq!(ids(Stage::One), (1..=10).collect::<Vec<_>>());
    assert_eq!(ids(Stage::Two).len(), 10);
    assert_eq!(ids(Stage::Three), (1..=17).collect::<Vec<_>>());
    let group = |id: u8| ActionId::new(id).map(ActionId::group);
    for id in 1..=5 {
        assert_eq!(group(id), Some(ActionGroup::Motor));
    }
    for id in 6..=10 {
        assert_eq!(group(id), Some(ActionGroup::Virtual));
    }
    for id in 11..=14 {
        assert_eq!(group(id), Some(ActionGroup::Attentional));
    }
    for id in 15..=17 {
        assert_eq!(group(id), Some(ActionGroup::TopDown));
    }
    for id in 18..=19 {
        assert_eq!(group(id), Some(ActionGroup::Trace));
    }
    assert_eq!(group(0), None);
    assert_eq!(group(20), None);
    assert_eq!(Stage::Four.actions(), 19);
}

#[test]
fn fovea_regions_match_the_state_grid() {
    assert_eq!(Region::TopLeft.state_cells(), [0, 1, 4, 5]);
    assert_eq!(Region::Centre.state_cells(), [5, 6, 9, 10]);
    // A 16×16 cell is in a region exactly when its 4×4 state cell is.
    for r in Region::ALL {
        for cell in 0..256 {
            let k = (cell / 16 / 4) * 4 + (cell % 16) / 4;
            assert_eq!(
                r.contains_cell(cell),
                r.state_cells().contains(&k),
                "{r:?} {cell}"
            );
        }
    }
}

const LEFT_TOP: usize = 2 * 16 + 2; // quadrant 0, outside the centre
const RIGHT_BOTTOM: usize = 14 * 16 + 13;
const CENTRE: usize = 8 * 16 + 8;

#[test]
fn motor_reward_toward_pays_a_move_toward_the_winner_before_it() {
    let t = MotorReward::Toward;
    // The winner in the centre after the action.
    assert!(motor_on_winner(t, None, Some(CENTRE), 0.0, 0.0));
    // A yaw step toward the winner's half (left is positive yaw).
    assert!(motor_on_winner(t, Some(LEFT_TOP), Some(LEFT_TOP), 0.1, 0.0));
    assert!(!motor_on_winner(
        t,
        Some(LEFT_TOP),
        Some(LEFT_TOP),
        -0.1,
        0.0
    ));
    assert!(motor_on_winner(t, Some(RIGHT_BOTTOM), None, -0.1, 0.0));
    // A pitch step toward it (up is negative pitch).
    assert!(motor_on_winner(t, Some(LEFT_TOP), None, 0.0, -0.1));
    assert!(motor_on_winner(t, Some(RIGHT_BOTTOM), None, 0.0, 0.1));
    assert!(!motor_on_winner(t, Some(RIGHT_BOTTOM), None, 0.0, -0.1));
    // Staying still off-centre earns nothing; with no winner nothing either.
    assert!(!motor_on_winner(
        t,
        Some(LEFT_TOP),
        Some(LEFT_TOP),
        0.0,
        0.0
    ));
    assert!(!motor_on_winner(t, None, None, 0.1, 0.1));
}

/// The bug of the earlier reading: looking down was paid whenever the winner was in the
/// lower half before the move, which is where Marta's own body is.
#[test]
fn motor_reward_emerge_judges_the_winner_after_the_move() {
    let e = MotorReward::Emerge;
    let bottom = 12 * 16 + 8; // lower half, right of the centre columns
    // Pitch down (+) with the winner in the lower half before but the upper half after.
    assert!(!motor_on_winner(e, Some(bottom), Some(LEFT_TOP), 0.0, 0.1));
    assert!(motor_on_winner(
        MotorReward::Toward,
        Some(bottom),
        Some(LEFT_TOP),
        0.0,
        0.1
    ));
    // The winner emerges in the half the head moved toward: down → rows 8–15, up →
    // rows 0–7, left (+yaw) → columns 0–7, right → columns 8–15.
    assert!(motor_on_winner(e, None, Some(bottom), 0.0, 0.1));
    assert!(motor_on_winner(e, None, Some(LEFT_TOP), 0.0, -0.1));
    assert!(motor_on_winner(e, None, Some(LEFT_TOP), 0.1, 0.0));
    assert!(!motor_on_winner(e, None, Some(LEFT_TOP), -0.1, 0.0));
    assert!(motor_on_winner(e, None, Some(RIGHT_BOTTOM), -0.1, 0.0));
    // A still head is paid for a centred winner only; no winner, no pay.
    assert!(motor_on_winner(e, Some(LEFT_TOP), Some(CENTRE), 0.0, 0.0));
    assert!(!motor_on_winner(e, Some(CENTRE), Some(LEFT_TOP), 0.0, 0.0));
    assert!(!motor_on_winner(e, Some(LEFT_TOP), None, 0.1, 0.0));
}

#[test]
fn virtual_reward_triggers_and_non_triggers() {
    let e = MotorReward::Emerge;
    let still = (0.0, 0.0);
    assert!(actuator_on_winner(
        e,
        id(6),
        None,
        Some(LEFT_TOP),
        still,
        Region::TopLeft
    ));
    assert!(!actuator_on_winner(
        e,
        id(6),
        None,
        Some(RIGHT_BOTTOM),
        still,
        Region::TopLeft
    ));
    assert!(actuator_on_winner(
        e,
        id(10),
        None,
        Some(CENTRE),
        still,
        Region::Centre
    ));
    assert!(!actuator_on_winner(
        e,
        id(9),
        None,
        None,
        still,
        Region::BottomRight
    ));
    // Top-down actions have no actuator rule.
    assert!(!actuator_on_winner(
        e,
        id(15),
        Some(CENTRE),
        Some(CENTRE),
        still,
        Region::Centre
    ));
}

/// A salience map with one hot cell (or none).
fn salience(cell: Option<usize>) -> [f32; 256] {
    let mut l = [0.0; 256];
    if let Some(c) = cell {
        l[c] = 0.8;
    }
    l
}

fn winner(cell: usize) -> WinnerInfo {
    WinnerInfo {
        cell,
        top_down: false,
        color: [200.0, 10.0, 10.0],
        depth: 1.2,
        moving: true,
    }
}

fn obs(l: &[f32; 256], cell: Option<usize>) -> Observation<'_> {
    Observation {
        salience: l,
        winner: cell.map(winner),
        top_down_at_winner: None,
        fell: false,
        limit: None,
        sighting: Default::default(),
    }
}

/// Stage `n`.
fn st(n: u8) -> Stage {
    Stage::try_from(n).unwrap()
}

/// Action id `n`.
fn id(n: u8) -> ActionId {
    ActionId::new(n).unwrap()
}

fn cognition(stage: u8, cfg: CognitionConfig) -> Cognition {
    let mut c = Cognition::new(
        &cfg,
        st(stage),
        ProceduralMemory::new(st(stage), st(stage).actions()),
        Mode::Train,
    )
    .unwrap();
    c.begin_episode(1, 10, 42);
    c
}

/// A memory whose greedy action in `state` is `action`.
fn forcing(stage: u8, state: impl Into<u32>, action: u8) -> ProceduralMemory {
    let state = state.into();
    let mut m = ProceduralMemory::new(st(stage), st(stage).actions());
    m.recall_or_create(state, 0.0, &mut StdRng::seed_from_u64(0));
    m.row_mut(state).unwrap()[action as usize - 1] = 1.0;
    m
}

fn forced(stage: u8, state: impl Into<u32>, action: u8, cfg: CognitionConfig) -> Cognition {
    let cfg = CognitionConfig {
        epsilon_start: 0.0,
        epsilon_end: 0.0,
        ..cfg
    };
    let mut c =
        Cognition::new(&cfg, st(stage), forcing(stage, state, action), Mode::Train).unwrap();
    c.begin_episode(1, 10, 1);
    c
}

#[test]
fn new_row_reward_triggers_on_a_new_state_only() {
    let mut c = cognition(1, CognitionConfig::default());
    let a = salience(Some(LEFT_TOP));
    let b = salience(Some(RIGHT_BOTTOM));
    assert!(c.step(&obs(&a, Some(LEFT_TOP))).new_row);
    let r = c.step(&obs(&b, Some(RIGHT_BOTTOM))).clone();
    assert!(r.new_row);
    assert_eq!(r.reward[Term::NewRow], 1.0);
    let r = c.step(&obs(&a, Some(LEFT_TOP))).clone();
    assert!(!r.new_row);
    assert_eq!(r.reward[Term::NewRow], 0.0);
    assert_eq!(c.memory().len(), 2);
}

#[test]
fn actuator_reward_is_credited_to_the_previous_action() {
    // State of a left-top winner; force action 3 (yaw +step, toward the left).
    let l = salience(Some(LEFT_TOP));
    let s = encode(&l);
    let mut c = forced(1, s, 3, CognitionConfig::default());
    let first = c.step(&obs(&l, Some(LEFT_TOP))).clone();
    assert_eq!(first.command.unwrap().action, id(3));
    assert_eq!(first.command.unwrap().yaw_delta, 0.1);
    let second = c.step(&obs(&l, Some(LEFT_TOP))).clone();
    assert_eq!(second.reward[Term::Actuator], 1.0);
    // Action 2 (yaw −step, away) earns nothing.
    let mut c = forced(1, s, 2, CognitionConfig::default());
    c.step(&obs(&l, Some(LEFT_TOP)));
    assert_eq!(c.step(&obs(&l, Some(LEFT_TOP))).reward[Term::Actuator], 0.0);
}

#[test]
fn top_down_reward_band_needs_an_emphasis_and_a_map_value_of_0_5() {
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    let cfg = CognitionConfig {
        volition: true,
        top_down_reward: TopDownReward::Band,
        ..Default::default()
    };
    let mut c = forced(3, s, 15, cfg.clone());
    let cmd = c.step(&obs(&l, Some(CENTRE))).command.unwrap();
    assert_eq!(cmd.emphasis, Some(Emphasis::Color));
    let hit = Observation {
        top_down_at_winner: Some(0.5),
        ..obs(&l, Some(CENTRE))
    };
    assert_eq!(c.step(&hit).reward[Term::TopDown], 1.0);
    let miss = Observation {
        top_down_at_winner: Some(0.25),
        ..obs(&l, Some(CENTRE))
    };
    assert_eq!(c.step(&miss).reward[Term::TopDown], 0.0);
    // Without an emphasis there is no top-down reward.
    let mut c = forced(3, s, 1, cfg);
    c.step(&obs(&l, Some(CENTRE)));
    assert_eq!(c.step(&hit).reward[Term::TopDown], 0.0);
}

#[test]
fn top_down_credit_on_action_pays_only_after_a_top_down_action() {
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    fn hit(l: &[f32; 256]) -> Observation<'_> {
        Observation {
            top_down_at_winner: Some(1.0),
            ..obs(l, Some(CENTRE))
        }
    }
    // The memory picks 15 (emphasise colour) in state s, then 1 (stay) in state t.
    let t = encode(&salience(Some(LEFT_TOP)));
    let lt = salience(Some(LEFT_TOP));
    for (credit, after_stay) in [
        (TopDownCredit::EveryStep, 1.0),
        (TopDownCredit::OnAction, 0.0),
    ] {
        let cfg = CognitionConfig {
            volition: true,
            top_down_reward: TopDownReward::Band,
            top_down_credit: credit,
            epsilon_start: 0.0,
            epsilon_end: 0.0,
            ..Default::default()
        };
        let mut m = forcing(3, s, 15);
        m.recall_or_create(u32::from(t), 0.0, &mut StdRng::seed_from_u64(0));
        m.row_mut(u32::from(t)).unwrap()[0] = 1.0;
        let mut c = Cognition::new(&cfg, st(3), m, Mode::Train).unwrap();
        c.begin_episode(1, 10, 1);
        assert_eq!(c.step(&hit(&l)).command.unwrap().action, id(15));
        let r = c
            .step(&Observation {
                top_down_at_winner: Some(1.0),
                ..obs(&lt, Some(CENTRE))
            })
            .clone();
        assert_eq!(
            r.reward[Term::TopDown],
            1.0,
            "{credit:?}: after the top-down action"
        );
        assert_eq!(r.command.unwrap().action, id(1));
        assert_eq!(
            c.step(&hit(&l)).reward[Term::TopDown],
            after_stay,
            "{credit:?}: after a stay"
        );
    }
}

#[test]
fn episode_ends_with_penalty_on_fall_limit_and_no_salience() {
    let l = salience(Some(CENTRE));
    let none = salience(None);
    for (name, make) in [
        (
            "fell",
            Box::new(|o: Observation<'static>| Observation { fell: true, ..o })
                as Box<dyn Fn(Observation<'static>) -> Observation<'static>>,
        ),
        (
            "limit",
            Box::new(|o: Observation<'static>| Observation {
                limit: Some(marta_vocab::JointLimit::YawHigh),
                ..o
            }),
        ),
    ] {
        let l: &'static [f32; 256] = Box::leak(Box::new(l));
        let mut c = cognition(1, CognitionConfig::default());
        c.step(&obs(l, Some(CENTRE)));
        let r = c.step(&make(obs(l, Some(CENTRE)))).clone();
        assert_eq!(r.reward[Term::Penalty], -10.0, "{name}");
        assert!(r.end.is_some_and(EpisodeEnd::is_failure), "{name}");
        assert!(r.command.is_none() && c.ended());
    }
    // Six steps in a row without salience (more than 5); five do not end it.
    let mut c = cognition(1, CognitionConfig::default());
    c.step(&obs(&l, Some(CENTRE)));
    for _ in 0..5 {
        let r = c.step(&obs(&none, None)).clone();
        assert!(r.end.is_none() && r.reward[Term::Penalty] == 0.0);
    }
    let r = c.step(&obs(&none, None)).clone();
    assert_eq!(r.end, Some(EpisodeEnd::NoSalience));
    assert_eq!(r.reward[Term::Penalty], -10.0);
    // Salience in between resets the count.
    let mut c = cognition(1, CognitionConfig::default());
    for k in 0..20 {
        let r = if k % 6 == 5 {
            c.step(&obs(&l, Some(CENTRE))).clone()
        } else {
            c.step(&obs(&none, None)).clone()
        };
        assert!(r.end.is_none(), "step {k}");
    }
}

#[test]
fn episode_ends_after_max_steps_without_penalty() {
    let l = salience(Some(CENTRE));
    let mut c = cognition(
        1,
        CognitionConfig {
            max_steps: 500,
            ..Default::default()
        },
    );
    for t in 0..500 {
        assert!(c.step(&obs(&l, Some(CENTRE))).command.is_some(), "step {t}");
    }
    let r = c.step(&obs(&l, Some(CENTRE))).clone();
    assert_eq!(r.end, Some(EpisodeEnd::MaxSteps));
    assert_eq!(r.reward[Term::Penalty], 0.0);
}

#[test]
fn terminal_steps_do_not_bootstrap() {
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    let cfg = CognitionConfig {
        alpha: 1.0,
        ..Default::default()
    };
    let mut c = forced(1, s, 1, cfg);
    c.step(&obs(&l, Some(CENTRE)));
    c.step(&Observation {
        fell: true,
        ..obs(&l, Some(CENTRE))
    });
    // Q(s, stay) = penalty + actuator (winner in the centre) with no γ·max term.
    assert_eq!(c.memory().row(u32::from(s)).unwrap()[0], -10.0 + 1.0);
}

#[test]
fn attentional_actions_winner_fovea_move_toward_the_winner_and_the_fovea() {
    let l = salience(Some(RIGHT_BOTTOM));
    let s = encode(&l);
    let cfg = CognitionConfig {
        volition: true,
        neck_step: 0.05,
        attentional_actions: AttentionalActions::WinnerFovea,
        ..Default::default()
    };
    for (action, yaw, pitch) in [
        (11, -0.05, 0.0),
        (12, 0.0, 0.05),
        (13, 0.0, 0.0),
        (14, 0.0, 0.0),
    ] {
        let mut c = forced(3, s, action, cfg.clone());
        let cmd = c.step(&obs(&l, Some(RIGHT_BOTTOM))).command.unwrap();
        assert_eq!(
            (cmd.yaw_delta, cmd.pitch_delta),
            (yaw, pitch),
            "action {action}"
        );
        // The goals stay the configured ones.
        assert_eq!(cmd.goals.region, Region::Centre);
        assert_eq!(cmd.goals.distance, cfg.goal_distance);
        assert_eq!(cmd.goals.color, cfg.goal_color);
    }
}

/// The default reading: 11/12 yaw toward/away from the fovea's region, 13/14 pitch
/// toward/away; nothing moves while the fovea is the centre, whatever the winner.
#[test]
fn attentional_actions_fovea_move_toward_and_away_from_the_fovea_region() {
    let l = salience(Some(RIGHT_BOTTOM));
    let s = encode(&l);
    let cfg = CognitionConfig {
        volition: true,
        neck_step: 0.05,
        epsilon_start: 0.0,
        epsilon_end: 0.0,
        ..Default::default()
    };
    assert_eq!(cfg.attentional_actions, AttentionalActions::Fovea);
    // The fovea starts in the centre: no move, and a still head's zeros stay positive.
    for action in 11..=14 {
        let mut c = forced(3, s, action, cfg.clone());
        let cmd = c.step(&obs(&l, Some(RIGHT_BOTTOM))).command.unwrap();
        assert_eq!(cmd.yaw_delta.to_bits(), 0, "action {action}");
        assert_eq!(cmd.pitch_delta.to_bits(), 0, "action {action}");
    }
    // Fovea on quadrant 0 (top-left, action 6), then each attentional action.
    for (action, yaw, pitch) in [
        (11, 0.05, 0.0),
        (12, -0.05, 0.0),
        (13, 0.0, -0.05),
        (14, 0.0, 0.05),
    ] {
        let mut m = ProceduralMemory::new(st(3), 17);
        let other = encode(&salience(Some(LEFT_TOP)));
        for (state, a) in [(other, 6u8), (s, action)] {
            m.recall_or_create(u32::from(state), 0.0, &mut StdRng::seed_from_u64(0));
            m.row_mut(u32::from(state)).unwrap()[a as usize - 1] = 1.0;
        }
        let mut c = Cognition::new(&cfg, st(3), m, Mode::Train).unwrap();
        c.begin_episode(1, 10, 1);
        let l0 = salience(Some(LEFT_TOP));
        assert_eq!(
            c.step(&obs(&l0, Some(LEFT_TOP))).command.unwrap().fovea,
            Region::TopLeft
        );
        let cmd = c.step(&obs(&l, Some(RIGHT_BOTTOM))).command.unwrap();
        assert_eq!(cmd.action, id(action));
        assert_eq!(
            (cmd.yaw_delta, cmd.pitch_delta),
            (yaw, pitch),
            "action {action}"
        );
    }
}

#[test]
fn growth_from_10_to_17_actions_keeps_the_old_values() {
    let mut m = ProceduralMemory::new(st(2), 10);
    let mut rng = StdRng::seed_from_u64(5);
    for s in [3u32, 77, 4000] {
        m.recall_or_create(s, 0.01, &mut rng);
    }
    m.row_mut(77).unwrap()[9] = 4.5;
    let before = m.clone();
    m.grow(st(3), 17);
    assert_eq!(m.actions(), 17);
    for s in [3u32, 77, 4000] {
        assert_eq!(&m.row(s).unwrap()[..10], before.row(s).unwrap());
        assert!(m.row(s).unwrap()[10..].iter().all(|&v| v == 0.0));
    }
    assert_eq!(m.states(), before.states());
}

fn temp(name: &str) -> std::path::PathBuf {
    // In `marta-tests`, which `make test` removes after a passing run.
    let d = std::env::temp_dir()
        .join("marta-tests")
        .join(format!("mem-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sample_memory() -> ProceduralMemory {
    let mut m = ProceduralMemory::new(st(1), 10);
    let mut rng = StdRng::seed_from_u64(9);
    for s in [0u32, 65535, 12, 999] {
        m.recall_or_create(s, 0.01, &mut rng);
    }
    m.row_mut(12).unwrap()[3] = -7.25;
    m
}

#[test]
fn save_then_load_gives_bit_identical_memory() {
    let d = temp("roundtrip");
    let p = d.join("stage1.qmem");
    let m = sample_memory();
    m.save(&p).unwrap();
    let back = ProceduralMemory::load(&p).unwrap();
    assert_eq!(back.to_bytes(), m.to_bytes());
    assert_eq!(back, m);
    // Into stage 3 it grows; into stage 2 it stays at 10.
    assert_eq!(
        ProceduralMemory::load_for_stage(&p, st(3))
            .unwrap()
            .actions(),
        17
    );
    assert_eq!(
        ProceduralMemory::load_for_stage(&p, st(2))
            .unwrap()
            .actions(),
        10
    );
}

#[test]
fn bad_files_get_clear_errors_naming_the_file() {
    let d = temp("bad");
    let good = sample_memory().to_bytes();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("truncated", good[..good.len() - 9].to_vec()),
        ("empty", Vec::new()),
        ("magic", b"NOTMARTA and more bytes here".to_vec()),
        ("version", {
            let mut b = good.clone();
            b[8] = 4;
            b
        }),
        ("corrupt", {
            let mut b = good.clone();
            b[30] ^= 0xFF;
            b
        }),
    ];
    for (name, bytes) in cases {
        let p = d.join(format!("{name}.qmem"));
        std::fs::write(&p, bytes).unwrap();
        let err = ProceduralMemory::load(&p).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains(p.to_str().unwrap()), "{name}: {msg}");
        match (name, &err) {
            ("truncated", MemoryError::Truncated { .. })
            | ("empty" | "magic", MemoryError::BadMagic { .. })
            | ("version", MemoryError::WrongVersion { found: 4, .. })
            | ("corrupt", MemoryError::Corrupt { .. }) => {}
            _ => panic!("{name}: unexpected {err:?}"),
        }
    }
    // A stage-3 memory cannot go back to stage 2.
    let mut m = sample_memory();
    m.grow(st(3), 17);
    let p = d.join("s3.qmem");
    m.save(&p).unwrap();
    let err = ProceduralMemory::load_for_stage(&p, st(2)).unwrap_err();
    assert!(matches!(err, MemoryError::WrongStage { .. }) && err.to_string().contains("s3.qmem"));
    let missing = ProceduralMemory::load(&d.join("missing.qmem")).unwrap_err();
    assert!(missing.to_string().contains("missing.qmem"));
}

#[test]
fn a_save_replaces_the_file_whole_and_a_failed_one_leaves_what_was_there() {
    let d = temp("failsave");
    let p = d.join("good.qmem");
    let good = sample_memory();
    good.save(&p).unwrap();
    let mut newer = good.clone();
    newer.row_mut(0).unwrap()[0] = 99.0;
    newer.save(&p).unwrap();
    assert_eq!(ProceduralMemory::load(&p).unwrap(), newer);
    // Make a save fail: a folder with a file in it stands where the memory would go.
    let q = d.join("folder.qmem");
    std::fs::create_dir_all(&q).unwrap();
    std::fs::write(q.join("inside"), b"kept").unwrap();
    let err = good.save(&q).unwrap_err();
    assert!(matches!(err, MemoryError::Write(_)), "{err:?}");
    assert!(err.to_string().contains("folder.qmem"), "{err}");
    assert_eq!(std::fs::read(q.join("inside")).unwrap(), b"kept");
    let mut left: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["folder.qmem", "good.qmem"],
        "no temporary file is left"
    );
}

#[test]
fn cognition_is_deterministic_for_a_seed() {
    let run = |seed| {
        let cfg = CognitionConfig {
            curiosity: true,
            ..Default::default()
        };
        let mut c =
            Cognition::new(&cfg, st(2), ProceduralMemory::new(st(2), 10), Mode::Train).unwrap();
        let mut trace = Vec::new();
        for ep in 1..=3 {
            c.begin_episode(ep, 3, episode_seed(seed, st(2), ep));
            for k in 0..60usize {
                let cell = (k * 37) % 256;
                let l = salience(Some(cell));
                let r = c.step(&obs(&l, Some(cell)));
                trace.push((
                    r.state,
                    r.command.map(|c| c.action),
                    r.reward.total().to_bits(),
                ));
                if c.ended() {
                    break;
                }
            }
        }
        (trace, c.into_memory().to_bytes())
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7).0, run(8).0);
}

#[test]
fn test_mode_is_greedy_and_does_not_learn() {
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    let m = forcing(1, s, 4);
    let mut c = Cognition::new(&CognitionConfig::default(), st(1), m.clone(), Mode::Test).unwrap();
    c.begin_episode(1, 200, 3);
    for _ in 0..20 {
        let r = c.step(&obs(&l, Some(CENTRE))).clone();
        assert_eq!(r.epsilon, 0.0);
        assert_eq!(r.command.unwrap().action, id(4));
    }
    // An unseen state is not added in test mode.
    let other = salience(Some(LEFT_TOP));
    assert!(c.step(&obs(&other, Some(LEFT_TOP))).new_row);
    assert_eq!(c.into_memory(), m);
}

/// The bug of the earlier rule: an unseen state acted on a row of zeros, so test mode
/// always stayed there, and an empty memory never moved.
#[test]
fn test_mode_acts_at_random_on_unseen_states_without_storing_them() {
    let run = |seed: u64| {
        let m = ProceduralMemory::new(st(1), 10);
        let mut c = Cognition::new(&CognitionConfig::default(), st(1), m, Mode::Test).unwrap();
        c.begin_episode(1, 200, seed);
        let actions: Vec<u8> = (0..200)
            .map(|i| {
                let cell = [LEFT_TOP, RIGHT_BOTTOM, CENTRE][i % 3];
                let l = salience(Some(cell));
                let r = c.step(&obs(&l, Some(cell))).clone();
                assert!(r.new_row, "every state stays unseen");
                assert_eq!(r.epsilon, 0.0);
                assert_eq!(r.choice, Some(Choice::Exploit));
                assert!(r.q_values[..10].iter().all(|v| (0.0..0.01).contains(v)));
                r.command.unwrap().action.get()
            })
            .collect();
        assert!(c.memory().is_empty(), "nothing is stored");
        actions
    };
    let a = run(3);
    let moved = a.iter().filter(|&&x| x != 1).count();
    let distinct: std::collections::BTreeSet<u8> = a.iter().copied().collect();
    assert!(
        moved > 100 && distinct.len() == 10,
        "{moved} moves, {distinct:?}"
    );
    assert_eq!(a, run(3), "the same seed gives the same actions");
    assert_ne!(a, run(4));
}

#[test]
fn test_mode_has_no_curiosity_even_in_a_stage_with_it() {
    let cfg = CognitionConfig {
        curiosity: true,
        ..CognitionConfig::default()
    };
    // Every action is untried, so curiosity would be at its maximum; greedy is 4.
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    let mut c = Cognition::new(&cfg, st(2), forcing(2, s, 4), Mode::Test).unwrap();
    c.begin_episode(1, 200, 3);
    for _ in 0..50 {
        let r = c.step(&obs(&l, Some(CENTRE))).clone();
        assert_eq!(r.choice, Some(Choice::Exploit));
        assert_eq!(r.curiosity, 0.0);
        assert_eq!(r.command.unwrap().action, id(4));
    }
}

#[test]
fn the_random_policy_explores_uniformly_and_stores_nothing() {
    let cfg = CognitionConfig {
        curiosity: true,
        ..CognitionConfig::default()
    };
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    let m = forcing(1, s, 4);
    let mut c = Cognition::new(&cfg, st(1), m.clone(), Mode::Random).unwrap();
    c.begin_episode(1, 200, 5);
    let mut seen = std::collections::BTreeSet::new();
    for _ in 0..300 {
        let r = c.step(&obs(&l, Some(CENTRE))).clone();
        assert_eq!(r.epsilon, 1.0);
        assert_eq!(r.choice, Some(Choice::Explore));
        seen.insert(r.command.unwrap().action.get());
    }
    assert_eq!(seen.len(), 10, "{seen:?}");
    let other = salience(Some(LEFT_TOP));
    assert!(c.step(&obs(&other, Some(LEFT_TOP))).new_row);
    assert_eq!(c.into_memory(), m);
}

#[test]
fn limits_clamp_lets_the_episode_go_on_without_penalty() {
    let l = salience(Some(CENTRE));
    let cfg = CognitionConfig {
        limits: LimitRule::Clamp,
        ..CognitionConfig::default()
    };
    let mut c = cognition(1, cfg);
    c.step(&obs(&l, Some(CENTRE)));
    for _ in 0..10 {
        let r = c
            .step(&Observation {
                limit: Some(marta_vocab::JointLimit::YawHigh),
                ..obs(&l, Some(CENTRE))
            })
            .clone();
        assert_eq!(r.end, None);
        assert_eq!(r.reward[Term::Penalty], 0.0);
        assert!(r.command.is_some());
    }
}

/// Every choice of `steps` steps in one state of stage 2 with curiosity, ε = 0.
fn choices(cfg: CognitionConfig, steps: usize) -> Vec<StepReport> {
    let cfg = CognitionConfig {
        curiosity: true,
        epsilon_start: 0.0,
        epsilon_end: 0.0,
        ..cfg
    };
    let l = salience(Some(CENTRE));
    let mut c = cognition(2, cfg);
    (0..steps)
        .map(|_| c.step(&obs(&l, Some(CENTRE))).clone())
        .collect()
}

#[test]
fn curiosity_mode_off_never_makes_a_curious_choice_or_reward() {
    let off = choices(
        CognitionConfig {
            curiosity_mode: CuriosityMode::Off,
            ..CognitionConfig::default()
        },
        200,
    );
    assert!(off.iter().all(|r| r.choice == Some(Choice::Exploit)));
    assert!(
        off.iter()
            .all(|r| r.curiosity == 0.0 && r.reward[Term::Curiosity] == 0.0)
    );
    // On the choice, curiosity makes curious choices in the same setting.
    let on = choices(
        CognitionConfig {
            curiosity_mode: CuriosityMode::Choice,
            ..CognitionConfig::default()
        },
        200,
    );
    assert!(on.iter().any(|r| r.choice == Some(Choice::Curious)));
    assert!(on.iter().all(|r| r.reward[Term::Curiosity] == 0.0));
}

#[test]
fn curiosity_mode_reward_pays_c_for_an_untried_action_and_never_picks() {
    let r = choices(
        CognitionConfig {
            curiosity_mode: CuriosityMode::Reward,
            ..CognitionConfig::default()
        },
        40,
    );
    assert!(r.iter().all(|s| s.choice == Some(Choice::Exploit)));
    // The first action is untried with every action untried: c = 1, credited next step.
    assert_eq!(r[0].curiosity, 1.0);
    assert_eq!(r[1].reward[Term::Curiosity], 1.0);
    // Each greedy action earns its bonus once: after that it has been tried.
    let paid = r.iter().filter(|s| s.reward[Term::Curiosity] > 0.0).count();
    let distinct: std::collections::BTreeSet<u8> = r
        .iter()
        .filter_map(|s| s.command.map(|c| c.action.get()))
        .collect();
    assert!(paid <= distinct.len(), "{paid} bonuses for {distinct:?}");
    assert!(
        r.iter()
            .all(|s| s.reward.total() >= s.reward[Term::Curiosity])
    );
}

#[test]
fn curiosity_scope_episode_counts_an_action_tried_in_any_state() {
    // On the choice, so that the three steps in state a try different actions.
    let cfg = CognitionConfig {
        curiosity: true,
        curiosity_mode: CuriosityMode::Choice,
        epsilon_start: 0.0,
        epsilon_end: 0.0,
        ..CognitionConfig::default()
    };
    let a = salience(Some(CENTRE));
    let b = salience(Some(LEFT_TOP));
    for scope in [
        CuriosityScope::State,
        CuriosityScope::Episode,
        CuriosityScope::Memory,
    ] {
        let mut c = cognition(
            2,
            CognitionConfig {
                curiosity_scope: scope,
                ..cfg.clone()
            },
        );
        // Three actions in state a, then the first visit to state b.
        let tried: std::collections::BTreeSet<u8> = (0..3)
            .map(|_| c.step(&obs(&a, Some(CENTRE))).command.unwrap().action.get())
            .collect();
        assert!(tried.len() >= 2, "{tried:?}");
        let r = c.step(&obs(&b, Some(LEFT_TOP))).clone();
        let untried = match scope {
            CuriosityScope::State | CuriosityScope::Memory => 10,
            CuriosityScope::Episode => 10 - tried.len(),
        };
        assert_eq!(r.curiosity, decision::curiosity(untried, 10), "{scope:?}");
    }
    // Two or more tried actions make the two scopes differ (8 untried: 0.8, not 1).
    assert_eq!(decision::curiosity(8, 10), 0.8);
}

/// `memory` scope: what was tried in a state stays tried across episodes and a save
/// and load, so curiosity falls in a state as its actions are tried, not per episode.
#[test]
fn curiosity_scope_memory_keeps_the_tried_actions_with_the_row() {
    let cfg = CognitionConfig {
        curiosity: true,
        curiosity_scope: CuriosityScope::Memory,
        ..CognitionConfig::default()
    };
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    let mut c = cognition(2, cfg.clone());
    let first: std::collections::BTreeSet<u8> = (0..4)
        .map(|_| c.step(&obs(&l, Some(CENTRE))).command.unwrap().action.get())
        .collect();
    let mask = c.memory().tried(u32::from(s)).unwrap();
    assert_eq!(mask.count_ones() as usize, first.len());
    // A new episode (and a save → load) keeps the mask, so curiosity starts lower.
    let d = temp("tried");
    c.memory().save(&d.join("m.qmem")).unwrap();
    let m = ProceduralMemory::load(&d.join("m.qmem")).unwrap();
    assert_eq!(m.tried(u32::from(s)), Some(mask));
    let mut c = Cognition::new(&cfg, st(2), m, Mode::Train).unwrap();
    c.begin_episode(2, 10, 43);
    let r = c.step(&obs(&l, Some(CENTRE))).clone();
    assert_eq!(r.curiosity, decision::curiosity(10 - first.len(), 10));
    // The episode scope starts every episode afresh.
    let mut e = cognition(
        2,
        CognitionConfig {
            curiosity_scope: CuriosityScope::Episode,
            ..cfg
        },
    );
    assert_eq!(e.step(&obs(&l, Some(CENTRE))).curiosity, 1.0);
    // Test mode marks nothing.
    let m = forcing(2, s, 4);
    let mut t = Cognition::new(&CognitionConfig::default(), st(2), m, Mode::Test).unwrap();
    t.begin_episode(1, 10, 1);
    t.step(&obs(&l, Some(CENTRE)));
    assert_eq!(t.memory().tried(u32::from(s)), Some(0));
}

/// A memory file of format version 1 (before the tried masks) still loads, with
/// nothing tried, and is written back as version 2.
#[test]
fn a_version_1_memory_file_still_loads() {
    let m = sample_memory();
    let mut v1 = Vec::new();
    let v2 = m.to_bytes();
    v1.extend_from_slice(&v2[..8]);
    v1.extend_from_slice(&1u32.to_le_bytes());
    v1.extend_from_slice(&v2[12..21]);
    let row = 2 + 4 * 10;
    for k in 0..m.len() {
        let at = 21 + k * (row + 4);
        v1.extend_from_slice(&v2[at..at + row]);
    }
    let crc = crc32fast::hash(&v1);
    v1.extend_from_slice(&crc.to_le_bytes());
    let back = ProceduralMemory::from_bytes(&v1, std::path::Path::new("old.qmem")).unwrap();
    assert_eq!(back, m);
    assert_eq!(
        u32::from_le_bytes(back.to_bytes()[8..12].try_into().unwrap()),
        2
    );
    assert!(m.states().iter().all(|&s| back.tried(s) == Some(0)));
}

#[test]
fn goals_come_from_the_config_unless_the_winner_variant_is_chosen() {
    let l = salience(Some(LEFT_TOP));
    let base = CognitionConfig {
        volition: true,
        ..CognitionConfig::default()
    };
    let mut c = cognition(3, base.clone());
    let g = c.step(&obs(&l, Some(LEFT_TOP))).command.unwrap().goals;
    assert_eq!(g.color, base.goal_color);
    assert_eq!(g.distance, base.goal_distance);
    assert_eq!(g.region, Region::Centre);
    let mut c = cognition(
        3,
        CognitionConfig {
            goals: GoalSource::Winner,
            ..base
        },
    );
    let g = c.step(&obs(&l, Some(LEFT_TOP))).command.unwrap().goals;
    assert_eq!(g.color, winner(LEFT_TOP).color);
    assert_eq!(g.distance, winner(LEFT_TOP).depth);
    assert_eq!(g.region, Region::TopLeft);
}

/// The authors' motor rule: after a head step the winner lies in the outermost column
/// or row of the 4×4 grid on the side the head moved toward.
#[test]
fn motor_reward_edge_pays_a_winner_at_the_edge_toward_the_move() {
    let e = MotorReward::Edge;
    let left_column = 6 * 16 + 2; // 4×4 column 0
    let right_column = 6 * 16 + 13; // 4×4 column 3
    let top_row = 2 * 16 + 6; // 4×4 row 0
    let bottom_row = 13 * 16 + 6; // 4×4 row 3
    let left_half_inner = 6 * 16 + 5; // 4×4 column 1: the left half, not the edge
    // Left (+yaw) → the left column; right → the right column.
    assert!(motor_on_winner(e, None, Some(left_column), 0.1, 0.0));
    assert!(!motor_on_winner(e, None, Some(left_column), -0.1, 0.0));
    assert!(motor_on_winner(e, None, Some(right_column), -0.1, 0.0));
    // Up (−pitch) → the top row; down → the bottom row.
    assert!(motor_on_winner(e, None, Some(top_row), 0.0, -0.1));
    assert!(motor_on_winner(e, None, Some(bottom_row), 0.0, 0.1));
    assert!(!motor_on_winner(e, None, Some(top_row), 0.0, 0.1));
    // The half toward the move is not enough, which `emerge` pays.
    assert!(!motor_on_winner(e, None, Some(left_half_inner), 0.1, 0.0));
    assert!(motor_on_winner(
        MotorReward::Emerge,
        None,
        Some(left_half_inner),
        0.1,
        0.0
    ));
    // A still head: the centre, as before; no winner, nothing.
    assert!(motor_on_winner(e, None, Some(CENTRE), 0.0, 0.0));
    assert!(!motor_on_winner(e, None, Some(left_column), 0.0, 0.0));
    assert!(!motor_on_winner(e, None, None, 0.1, 0.0));
    assert_eq!(CognitionConfig::default().motor_reward, MotorReward::Edge);
}

/// The bug: under `limits = "clamp"` the motor reward judged the requested step, so a
/// saturated joint was paid for a move it did not make.
#[test]
fn clamp_judges_the_move_made_not_the_one_asked_for() {
    let left_column = 6 * 16 + 2;
    let l = salience(Some(left_column));
    let s = encode(&l);
    let cfg = CognitionConfig {
        limits: LimitRule::Clamp,
        ..CognitionConfig::default()
    };
    // Action 3 (yaw left): paid for a winner in the left column after a real move...
    let mut c = forced(1, s, 3, cfg.clone());
    c.step(&obs(&l, Some(left_column)));
    assert_eq!(
        c.step(&obs(&l, Some(left_column))).reward[Term::Actuator],
        1.0
    );
    // ...not when the yaw joint was held at its upper limit: no move, and a still
    // head is paid only for a centred winner.
    let mut c = forced(1, s, 3, cfg);
    c.step(&obs(&l, Some(left_column)));
    let held = Observation {
        limit: Some(marta_vocab::JointLimit::YawHigh),
        ..obs(&l, Some(left_column))
    };
    let r = c.step(&held).clone();
    assert_eq!(r.reward[Term::Actuator], 0.0);
    assert_eq!(r.end, None);
}

fn tolerance() -> FeatureTolerance {
    CognitionConfig::default().feature_tolerance()
}

fn seen(cell: usize, color: [f32; 3], depth: f32) -> WinnerInfo {
    WinnerInfo {
        cell,
        top_down: true,
        color,
        depth,
        moving: false,
    }
}

fn goals() -> Goals {
    let c = CognitionConfig::default();
    Goals {
        color: c.goal_color,
        distance: c.goal_distance,
        region: Region::Centre,
    }
}

/// The scene's colours as the renderer shades them (0.6 to 1.0 of the material).
const FLOOR: [f32; 3] = [0.55 * 255.0 * 0.8; 3];
const WALL: [f32; 3] = [0.8 * 204.0, 0.78 * 204.0, 0.72 * 204.0];
const SKY: [f32; 3] = [158.0, 194.0, 235.0];
const BLUE: [f32; 3] = [0.1 * 200.0, 0.2 * 200.0, 0.85 * 200.0];
const GREEN: [f32; 3] = [0.1 * 160.0, 0.7 * 160.0, 0.2 * 160.0];
const PIONEER: [f32; 3] = [0.85 * 170.0, 0.08 * 170.0, 0.06 * 170.0];

#[test]
fn top_down_feature_pays_nothing_under_colour_without_a_goal_coloured_object() {
    let (g, t) = (goals(), tolerance());
    for c in [FLOOR, WALL, SKY, BLUE, GREEN] {
        assert!(
            !holds_goal(Emphasis::Color, &seen(CENTRE, c, 1.5), &g, &t),
            "{c:?}"
        );
    }
}

#[test]
fn top_down_feature_pays_for_the_pioneer_in_the_winners_cell() {
    let (g, t) = (goals(), tolerance());
    for emphasis in [Emphasis::Color, Emphasis::Distance, Emphasis::Region] {
        assert!(
            holds_goal(emphasis, &seen(CENTRE, PIONEER, 1.6), &g, &t),
            "{emphasis:?}"
        );
    }
    // Three quarters red over the floor still reads as the goal colour.
    let mix = [0, 1, 2].map(|k| 0.75 * PIONEER[k] + 0.25 * FLOOR[k]);
    assert!(holds_goal(Emphasis::Color, &seen(3, mix, 4.0), &g, &t));
}

#[test]
fn top_down_feature_distance_does_not_pay_for_the_floor_at_the_goal_distance() {
    let (g, t) = (goals(), tolerance());
    for c in [FLOOR, WALL, SKY] {
        assert!(
            !holds_goal(Emphasis::Distance, &seen(CENTRE, c, 1.5), &g, &t),
            "{c:?}"
        );
    }
    // A block at the goal distance is an object there; one far away is not.
    assert!(holds_goal(
        Emphasis::Distance,
        &seen(CENTRE, BLUE, 1.5),
        &g,
        &t
    ));
    assert!(!holds_goal(
        Emphasis::Distance,
        &seen(CENTRE, GREEN, 3.0),
        &g,
        &t
    ));
}

#[test]
fn top_down_feature_region_needs_the_goal_region_and_the_goal_colour_or_distance() {
    let (g, t) = (goals(), tolerance());
    // In the centre, the floor (which the region emphasis itself makes salient) does
    // not pay; the Pioneer or a block at the goal distance does.
    assert!(!holds_goal(
        Emphasis::Region,
        &seen(CENTRE, FLOOR, 1.5),
        &g,
        &t
    ));
    assert!(holds_goal(
        Emphasis::Region,
        &seen(CENTRE, PIONEER, 4.0),
        &g,
        &t
    ));
    assert!(holds_goal(
        Emphasis::Region,
        &seen(CENTRE, GREEN, 1.4),
        &g,
        &t
    ));
    // The Pioneer outside the goal region does not pay under the region emphasis.
    assert!(!holds_goal(
        Emphasis::Region,
        &seen(LEFT_TOP, PIONEER, 1.5),
        &g,
        &t
    ));
}

#[test]
fn top_down_reward_feature_is_the_default_and_off_pays_nothing() {
    let cfg = CognitionConfig {
        volition: true,
        ..Default::default()
    };
    assert_eq!(cfg.top_down_reward, TopDownReward::Feature);
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    let on = |cell, color| Observation {
        winner: Some(seen(cell, color, 1.5)),
        top_down_at_winner: Some(1.0),
        ..obs(&l, Some(cell))
    };
    let mut c = forced(3, s, 15, cfg.clone());
    c.step(&on(CENTRE, FLOOR));
    assert_eq!(
        c.step(&on(CENTRE, FLOOR)).reward[Term::TopDown],
        0.0,
        "the map alone"
    );
    assert_eq!(c.step(&on(CENTRE, PIONEER)).reward[Term::TopDown], 1.0);
    let off = CognitionConfig {
        top_down_reward: TopDownReward::Off,
        ..cfg
    };
    let mut c = forced(3, s, 15, off);
    c.step(&on(CENTRE, PIONEER));
    assert_eq!(c.step(&on(CENTRE, PIONEER)).reward[Term::TopDown], 0.0);
}

#[test]
fn the_authors_fixed_rewards_pay_every_step_each_attentional_action_and_the_step_limit() {
    let l = salience(Some(CENTRE));
    let s = encode(&l);
    let cfg = CognitionConfig {
        volition: true,
        step_reward: 1.0,
        attentional_reward: 1.0,
        max_steps_penalty: -100.0,
        max_steps: 3,
        ..Default::default()
    };
    // Action 11 with the fovea in the centre does not move the head: still +1 + 1.
    let mut c = forced(3, s, 11, cfg.clone());
    c.step(&obs(&l, Some(CENTRE)));
    let r = c.step(&obs(&l, Some(CENTRE))).clone();
    assert_eq!(r.reward[Term::Bonus], 2.0);
    c.step(&obs(&l, Some(CENTRE)));
    let r = c.step(&obs(&l, Some(CENTRE))).clone();
    assert_eq!(r.end, Some(EpisodeEnd::MaxSteps));
    assert_eq!(r.reward[Term::Penalty], -100.0);
    // Another action earns the step reward only.
    let mut c = forced(3, s, 1, cfg);
    c.step(&obs(&l, Some(CENTRE)));
    assert_eq!(c.step(&obs(&l, Some(CENTRE))).reward[Term::Bonus], 1.0);
    // By default there is none.
    let mut c = forced(3, s, 11, CognitionConfig::default());
    c.step(&obs(&l, Some(CENTRE)));
    assert_eq!(c.step(&obs(&l, Some(CENTRE))).reward[Term::Bonus], 0.0);
}

/// The bug: figures named ids 11–14 "yaw-to-winner, pitch-to-winner, yaw-to-fovea,
/// pitch-to-fovea" under the default `fovea` reading, where 13 is a pitch move.
#[test]
fn attentional_action_names_follow_the_reading() {
    let f = AttentionalActions::Fovea;
    let w = AttentionalActions::WinnerFovea;
    let names = |r: AttentionalActions| (11..=14).map(|i| r.action_name(id(i))).collect::<Vec<_>>();
    assert_eq!(
        names(f),
        [
            "yaw-toward-fovea",
            "yaw-away-from-fovea",
            "pitch-toward-fovea",
            "pitch-away-from-fovea"
        ]
    );
    assert_eq!(
        names(w),
        [
            "yaw-to-winner",
            "pitch-to-winner",
            "yaw-to-fovea",
            "pitch-to-fovea"
        ]
    );
    assert_eq!(f.action_name(id(3)), "yaw+");
}

#[test]
fn a_stage4_memory_asked_of_a_trace_state_it_never_saw_answers_new_instead_of_indexing_past_its_table()
 {
    let mut m = ProceduralMemory::new(Stage::Four, 19);
    let trace_state = (1u32 << 16) | (1 << 17) | 93;
    assert!(m.is_new(trace_state));
    assert_eq!(m.row(trace_state), None);
    m.recall_or_create(93, 0.01, &mut StdRng::seed_from_u64(0));
    m.recall_or_create(trace_state, 0.01, &mut StdRng::seed_from_u64(1));
    assert_eq!(
        m.row(trace_state),
        m.row(93),
        "a trace state starts as its view's row"
    );
    let back = ProceduralMemory::from_bytes(&m.to_bytes(), std::path::Path::new("m")).unwrap();
    assert_eq!(back, m);
    assert_eq!(m.to_bytes()[8], 3, "format version 3: 4-byte states");
}
