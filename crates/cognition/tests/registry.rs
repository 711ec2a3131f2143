//! The registry of learners: every entry has its own name and magic, makes an empty
//! memory of its kind whose file it reads back by the magic, and is what
//! `cognition.learner` names, in the config and in its messages.

#![allow(clippy::unwrap_used)]

use marta_cognition::procedural::Memory;
use marta_cognition::{Agent, CognitionConfig, LEARNERS, LearnerKind, Mode, Stage};
use std::collections::BTreeSet;
use std::path::Path;

#[test]
fn every_entry_has_its_own_name_and_magic_and_a_one_line_doc() {
    let names: BTreeSet<&str> = LEARNERS.iter().map(|e| e.name).collect();
    let magics: BTreeSet<&[u8; 8]> = LEARNERS.iter().map(|e| e.magic).collect();
    assert_eq!(names.len(), LEARNERS.len(), "{names:?}");
    assert_eq!(magics.len(), LEARNERS.len());
    for e in LEARNERS {
        assert!(!e.doc.is_empty() && !e.doc.contains('\n'), "{}", e.name);
        assert_eq!(
            LearnerKind::named(e.name).map(LearnerKind::name),
            Some(e.name)
        );
    }
    assert_eq!(
        LearnerKind::default().name(),
        "table",
        "the paper's is the default"
    );
    assert_eq!(LearnerKind::all().count(), LEARNERS.len());
}

#[test]
fn each_learner_makes_a_memory_of_its_kind_and_reads_its_file_back() {
    for kind in LearnerKind::all() {
        let cfg = CognitionConfig {
            learner: kind,
            ..Default::default()
        };
        let mut m = Memory::empty(&cfg, Stage::Two, 3);
        assert_eq!((m.kind(), m.stage(), m.actions()), (kind, Stage::Two, 10));
        assert!(m.is_empty() && m.suits(&cfg).is_ok());
        let mut rng = rand::SeedableRng::seed_from_u64(1);
        assert!(m.create(7, 0.01, &mut rng) && !m.is_new(7) && m.is_new(8));
        m.mark_tried(7, 4);
        assert_eq!(m.tried(7), Some(1 << 4));
        let bytes = m.to_bytes();
        assert!(bytes.starts_with(kind.entry().magic), "{}", kind.name());
        assert_eq!(LearnerKind::of_file(&bytes), Some(kind));
        let back = Memory::from_bytes(&bytes, Path::new("m")).unwrap();
        assert_eq!((back.kind(), back.to_bytes()), (kind, bytes));
        m.grow(Stage::Three, 17);
        assert_eq!((m.stage(), m.actions(), m.len()), (Stage::Three, 17, 1));
    }
    let err = Memory::from_bytes(b"NOTMARTA and more", Path::new("x.bin")).unwrap_err();
    assert!(err.to_string().contains("x.bin: not a marta"), "{err}");
}

#[test]
fn the_config_names_a_learner_by_its_registry_name() {
    for kind in LearnerKind::all() {
        let text = format!("learner = \"{}\"\n", kind.name());
        let cfg: CognitionConfig = toml::from_str(&text).unwrap();
        assert_eq!(cfg.learner, kind);
        let out = toml::to_string(&cfg).unwrap();
        assert!(out.lines().any(|l| l == text.trim_end()), "{out}");
    }
    let names: Vec<String> = LEARNERS.iter().map(|e| format!("`{}`", e.name)).collect();
    let err = toml::from_str::<CognitionConfig>("learner = \"forest\"\n").unwrap_err();
    let expected = format!("unknown variant `forest`, expected {}", names.join(" or "));
    assert!(err.to_string().contains(&expected), "{err}");
    let err = toml::from_str::<CognitionConfig>("learner = 3\n").unwrap_err();
    assert!(err.to_string().contains("wanted string or table"), "{err}");
}

#[test]
fn a_memory_of_another_learner_than_the_configs_is_refused_naming_both() {
    let (table, network) = (
        LearnerKind::named("table").unwrap(),
        LearnerKind::named("network").unwrap(),
    );
    let cfg = |learner| CognitionConfig {
        learner,
        ..Default::default()
    };
    let net = Memory::empty(&cfg(network), Stage::One, 1);
    let err = Agent::new(&cfg(table), Stage::One, net, Mode::Train)
        .err()
        .unwrap();
    assert_eq!(err.key, "cognition.learner");
    assert_eq!(
        err.reason,
        "the memory given is a network, but the config asks for the table"
    );
}
