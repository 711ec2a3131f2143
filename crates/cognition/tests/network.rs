//! The network learner: it learns tasks whose optimum is known, its file holds its
//! whole state bit for bit, bad files get errors naming them, and training is
//! deterministic.

#![allow(clippy::unwrap_used)]

use marta_cognition::decision::greedy;
use marta_cognition::network::{INPUTS, QNetwork, features};
use marta_cognition::procedural::Memory;
use marta_cognition::{
    Agent, CognitionConfig, Emphasis, LearnerKind, MemoryError, Mode, NetworkConfig, RewardTerms,
    Stage, Term,
};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::path::PathBuf;

/// The network learner of the registry.
fn network_kind() -> LearnerKind {
    LearnerKind::named("network").unwrap()
}

/// Small settings so the tests run quickly in a debug build.
fn small() -> NetworkConfig {
    NetworkConfig {
        replay: 500,
        batch: 16,
        target_period: 50,
        learning_rate: 3e-3,
        hidden: vec![16],
    }
}

fn map(cell: usize) -> [f32; 256] {
    let mut l = [0.0f32; 256];
    l[cell] = 1.0;
    l
}

fn input(cell: usize) -> Vec<f32> {
    let l = map(cell);
    features(&l, marta_cognition::state::encode(&l), None)
}

fn temp(name: &str) -> PathBuf {
    // In `marta-tests`, which `make test` removes after a passing run.
    let d = std::env::temp_dir()
        .join("marta-tests")
        .join(format!("qnet-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Random-action training on a 2-state chain: in A, action 0 leads to B (reward 0),
/// every other action ends with 0; in B, action 1 ends with +1, the others with 0.
/// So Q(B,1) = 1 and Q(A,0) = γ, every other Q is 0.
fn train_chain(net: &mut QNetwork, steps: usize, rng: &mut StdRng) {
    let (a, b) = (input(0), input(255));
    let mut in_b = false;
    for _ in 0..steps {
        let act = rng.random_range(0..10);
        if in_b {
            net.learn(&b, act, if act == 1 { 1.0 } else { 0.0 }, None, rng);
            in_b = false;
        } else if act == 0 {
            net.learn(&a, act, 0.0, Some(&b), rng);
            in_b = true;
        } else {
            net.learn(&a, act, 0.0, None, rng);
        }
    }
}

#[test]
fn dqn_finds_the_optimal_actions_and_values_of_a_two_state_chain() {
    let mut net = QNetwork::new(Stage::One, 10, &small(), 0.9, 3);
    let mut rng = StdRng::seed_from_u64(4);
    train_chain(&mut net, 3000, &mut rng);
    let (qa, qb) = (net.recall(&input(0)), net.recall(&input(255)));
    assert_eq!(greedy(&qb), 1, "{qb:?}");
    assert_eq!(greedy(&qa), 0, "{qa:?}");
    assert!((qb[1] - 1.0).abs() < 0.1, "Q(B,1) = {}", qb[1]);
    assert!((qa[0] - 0.9).abs() < 0.1, "Q(A,0) = {} vs γ = 0.9", qa[0]);
    for (k, q) in qa.iter().enumerate().skip(1) {
        assert!(q.abs() < 0.1, "Q(A,{k}) = {q}");
    }
    assert_eq!(net.learning_steps(), 3000 - 15);
}

#[test]
fn the_emphasis_is_part_of_the_input() {
    // A contextual bandit on one map: action 3 pays under the colour emphasis, 7
    // under none; every transition ends, so Q* is the expected reward.
    let mut net = QNetwork::new(Stage::Three, 17, &small(), 0.99, 5);
    let l = map(40);
    let s = marta_cognition::state::encode(&l);
    let xs = [
        features(&l, s, None),
        features(&l, s, Some(Emphasis::Color)),
    ];
    let mut rng = StdRng::seed_from_u64(6);
    for i in 0..2000 {
        let act = rng.random_range(0..17);
        let best = if i % 2 == 0 { 7 } else { 3 };
        let r = if act == best { 1.0 } else { 0.0 };
        net.learn(&xs[i % 2], act, r, None, &mut rng);
    }
    let (none, color) = (net.recall(&xs[0]), net.recall(&xs[1]));
    assert_eq!(
        (greedy(&none), greedy(&color)),
        (7, 3),
        "{none:?} {color:?}"
    );
    assert!((none[7] - 1.0).abs() < 0.1 && (color[3] - 1.0).abs() < 0.1);
    assert_eq!(net.q_values(&l, Some(Emphasis::Color)), color);
}

#[test]
fn a_saved_and_loaded_network_trains_on_exactly_as_the_original() {
    let d = temp("roundtrip");
    let mut net = QNetwork::new(Stage::Two, 10, &small(), 0.99, 7);
    let mut rng = StdRng::seed_from_u64(8);
    train_chain(&mut net, 700, &mut rng); // the ring (500) has wrapped
    net.see(12);
    net.mark_tried(12, 4);
    let p = d.join("net.qnet");
    net.save(&p).unwrap();
    let mut back = QNetwork::load(&p).unwrap();
    assert_eq!(back.to_bytes(), net.to_bytes());
    assert_eq!(back.seen().tried(12), Some(1 << 4));
    train_chain(&mut net, 300, &mut StdRng::seed_from_u64(10));
    train_chain(&mut back, 300, &mut StdRng::seed_from_u64(10));
    let bits = |q: Vec<f32>| q.into_iter().map(f32::to_bits).collect::<Vec<_>>();
    assert_eq!(bits(back.recall(&input(0))), bits(net.recall(&input(0))));
    assert_eq!(back.to_bytes(), net.to_bytes());
    assert_eq!(net.learning_steps(), 1000 - 15);
}

#[test]
fn a_stage_2_file_grows_into_stage_3_and_not_back() {
    let d = temp("stages");
    let mut net = QNetwork::new(Stage::Two, 10, &small(), 0.99, 9);
    train_chain(&mut net, 100, &mut StdRng::seed_from_u64(1));
    let p = d.join("s2.qnet");
    net.save(&p).unwrap();
    let grown = QNetwork::load_for_stage(&p, Stage::Three).unwrap();
    assert_eq!((grown.stage(), grown.actions()), (Stage::Three, 17));
    let (old, new) = (net.recall(&input(0)), grown.recall(&input(0)));
    assert_eq!(&new[..10], &old[..]);
    assert!(new[10..].iter().all(|v| v.to_bits() == 0));
    assert_eq!(
        QNetwork::load_for_stage(&p, Stage::Two).unwrap().actions(),
        10
    );
    let p3 = d.join("s3.qnet");
    grown.save(&p3).unwrap();
    let err = QNetwork::load_for_stage(&p3, Stage::Two).unwrap_err();
    assert!(matches!(err, MemoryError::WrongStage { .. }), "{err:?}");
    assert!(err.to_string().contains("s3.qnet"));
    // The memory reads either kind of file by its magic.
    let m = Memory::load_for_stage(&p, Stage::Three).unwrap();
    assert!(m.downcast_ref::<QNetwork>().is_some() && m.actions() == 17);
}

#[test]
fn bad_network_files_get_clear_errors_naming_the_file() {
    let d = temp("bad");
    let mut net = QNetwork::new(Stage::One, 10, &small(), 0.99, 2);
    train_chain(&mut net, 40, &mut StdRng::seed_from_u64(2));
    let good = net.to_bytes();
    let flip = |at: usize| {
        let mut b = good.clone();
        b[at] ^= 0xFF;
        b
    };
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("truncated", good[..good.len() - 9].to_vec()),
        ("header", good[..30].to_vec()),
        ("empty", Vec::new()),
        ("magic", b"MARTAPM\0 a table, not a network".to_vec()),
        ("version", {
            let mut b = good.clone();
            b[8] = 2;
            b
        }),
        ("corrupt", flip(good.len() / 2)),
        ("stage", {
            let mut b = good.clone();
            b[12] = 9;
            b
        }),
    ];
    for (name, bytes) in cases {
        let p = d.join(format!("{name}.qnet"));
        std::fs::write(&p, bytes).unwrap();
        let err = QNetwork::load(&p).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains(p.to_str().unwrap()), "{name}: {msg}");
        match (name, &err) {
            ("truncated" | "header", MemoryError::Truncated { .. })
            | ("empty" | "magic", MemoryError::BadMagic { .. })
            | ("version", MemoryError::WrongVersion { found: 2, .. })
            | ("corrupt", MemoryError::Corrupt { .. })
            | ("stage", MemoryError::WrongStage { .. }) => {}
            _ => panic!("{name}: unexpected {err:?}"),
        }
    }
    let missing = QNetwork::load(&d.join("missing.qnet")).unwrap_err();
    assert!(matches!(missing, MemoryError::Io { .. }));
    assert!(missing.to_string().contains("missing.qnet"));
}

/// An agent with the network memory, trained for `steps` steps over a few maps,
/// with the emphasis changing.
fn agent_run(cfg: &CognitionConfig, steps: u32) -> Agent {
    let mut agent = Agent::new(
        cfg,
        Stage::Three,
        Memory::empty(cfg, Stage::Three, 1),
        Mode::Train,
    )
    .unwrap();
    agent.begin_episode(1, 10, 77);
    let emphases = [None, Some(Emphasis::Color), Some(Emphasis::Region)];
    for k in 0..steps as usize {
        let l = map((k * 37) % 256);
        let mut terms = RewardTerms::default();
        terms[Term::Actuator] = (k % 3) as f32;
        agent.step_with_emphasis(&l, emphases[k % 3], terms, None);
    }
    agent
}

fn network_cfg() -> CognitionConfig {
    CognitionConfig {
        learner: network_kind(),
        network: small(),
        curiosity: true,
        ..Default::default()
    }
}

#[test]
fn the_agent_learns_with_the_network_and_test_mode_freezes_it() {
    let cfg = network_cfg();
    let agent = agent_run(&cfg, 60);
    let net: &QNetwork = agent
        .memory()
        .downcast_ref()
        .expect("the config asks for a network");
    // 59 transitions credited, the first update once 16 were stored.
    assert_eq!(net.replay().len(), 59);
    assert_eq!(net.learning_steps(), 59 - 15);
    // Maps 37 apart: every 4×4 block lit in turn; seen states are the table's rows.
    assert_eq!(agent.memory().len(), 16);
    assert!(
        agent
            .memory()
            .tried(u32::from(marta_cognition::state::encode(&map(0))))
            .unwrap()
            != 0
    );
    // Test mode: acts on any state from the network's output, learns nothing.
    let before = net.to_bytes();
    let mut test = Agent::new(&cfg, Stage::Three, net.clone(), Mode::Test).unwrap();
    test.begin_episode(1, 1, 5);
    let mut l = [0.0f32; 256];
    l[3] = 1.0;
    l[200] = 1.0; // two blocks lit: a state never seen
    let act = test.step(&l, RewardTerms::default(), None);
    assert!(act.new_row);
    assert_eq!(
        &act.q_values[..17],
        &net.recall(&features(&l, act.state as u16, None))[..]
    );
    for k in 0..40 {
        test.step(&map(k * 5), RewardTerms::default(), None);
    }
    let after: &QNetwork = test.memory().downcast_ref().unwrap();
    assert_eq!(after.to_bytes(), before);
}

#[test]
fn the_same_seed_gives_the_same_network_bits() {
    let cfg = network_cfg();
    let (a, b) = (agent_run(&cfg, 80), agent_run(&cfg, 80));
    assert_eq!(a.memory().to_bytes(), b.memory().to_bytes());
    // A memory of the other kind than the config's learner is refused.
    let table = marta_cognition::ProceduralMemory::new(Stage::Three, 17);
    let err = Agent::new(&cfg, Stage::Three, table, Mode::Train)
        .err()
        .unwrap();
    assert_eq!(err.key, "cognition.learner");
    let net = Memory::empty(&cfg, Stage::Three, 1);
    let table_cfg = CognitionConfig::default();
    assert!(Agent::new(&table_cfg, Stage::Three, net, Mode::Train).is_err());
    let c = Agent::new(
        &cfg,
        Stage::Three,
        Memory::empty(&cfg, Stage::Three, 2),
        Mode::Train,
    )
    .unwrap();
    let d = Agent::new(
        &cfg,
        Stage::Three,
        Memory::empty(&cfg, Stage::Three, 1),
        Mode::Train,
    )
    .unwrap();
    assert_ne!(c.memory().to_bytes(), d.memory().to_bytes());
}

/// Prints a hash of the network trained with the defaults (hidden 64, batch 32),
/// for the check below to compare across thread counts.
#[test]
fn training_hash_for_the_thread_check() {
    if std::env::var_os("MARTA_THREAD_CHECK").is_none() {
        return;
    }
    let cfg = CognitionConfig {
        learner: network_kind(),
        network: NetworkConfig {
            target_period: 20,
            ..Default::default()
        },
        ..Default::default()
    };
    let a = agent_run(&cfg, 100);
    println!(
        "network-hash {:08x}",
        crc32fast_free(&a.memory().to_bytes())
    );
}

/// A small FNV-1a hash, to print one number per run.
fn crc32fast_free(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| {
        (h ^ u64::from(x)).wrapping_mul(0x100_0000_01b3)
    })
}

#[test]
fn training_bits_do_not_depend_on_the_thread_count() {
    let exe = std::env::current_exe().unwrap();
    let hash = |threads: &str| {
        let out = std::process::Command::new(&exe)
            .args([
                "--exact",
                "training_hash_for_the_thread_check",
                "--nocapture",
            ])
            .env("MARTA_THREAD_CHECK", "1")
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "{text}");
        text.lines()
            .find_map(|l| l.strip_prefix("network-hash ").map(str::to_owned))
            .unwrap_or_else(|| panic!("no hash in {text}"))
    };
    assert_eq!(hash("1"), hash("2"));
    assert_eq!(hash("1"), hash("4"));
}

#[test]
fn network_settings_parse_and_are_checked() {
    let cfg: CognitionConfig =
        toml::from_str("learner = \"network\"\n[network]\nbatch = 8\nhidden = [32, 16]\n").unwrap();
    assert_eq!(cfg.learner, network_kind());
    assert_eq!(cfg.network.batch, 8);
    assert_eq!(cfg.network.hidden, vec![32, 16]);
    assert_eq!(cfg.network.replay, 10_000);
    assert_eq!(
        CognitionConfig::default().learner,
        LearnerKind::named("table").unwrap()
    );
    let net = QNetwork::new(Stage::One, 10, &cfg.network, cfg.gamma, 1);
    assert_eq!(net.sizes(), &[INPUTS, 32, 16, 10]);
    assert!(toml::from_str::<CognitionConfig>("[network]\nbatchsize = 3\n").is_err());
    for (bad, key) in [
        (
            NetworkConfig {
                batch: 0,
                ..small()
            },
            "cognition.network.batch",
        ),
        (
            NetworkConfig {
                batch: 501,
                ..small()
            },
            "cognition.network.batch",
        ),
        (
            NetworkConfig {
                replay: 0,
                ..small()
            },
            "cognition.network.replay",
        ),
        (
            NetworkConfig {
                target_period: 0,
                ..small()
            },
            "cognition.network.target_period",
        ),
        (
            NetworkConfig {
                learning_rate: 0.0,
                ..small()
            },
            "cognition.network.learning_rate",
        ),
        (
            NetworkConfig {
                hidden: vec![],
                ..small()
            },
            "cognition.network.hidden",
        ),
        (
            NetworkConfig {
                hidden: vec![8, 0],
                ..small()
            },
            "cognition.network.hidden[1]",
        ),
    ] {
        let cfg = CognitionConfig {
            network: bad,
            ..Default::default()
        };
        assert_eq!(cfg.validate().unwrap_err().key, key);
    }
}
