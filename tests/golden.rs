//! Golden bits: the default curriculum (seed 1, on the main job's transport) and a
//! 20-episode stage-1 run (on every transport) give these very `metrics.csv` and memory
//! files, and a shortened curriculum gives the same files on every transport. The hashes of the stage-1
//! and stage-2 memory files and of their first eight `metrics.csv` columns were
//! recorded with the build before the actor graph and the shared vocabulary were
//! introduced. Stage 3 was pinned again when volition's goals became fixed by the
//! config (the Pioneer's red as rendered, 1.5 m, the centre) instead of following the
//! winner. The whole-file hashes of `metrics.csv` were pinned when the `r_curiosity`
//! column joined the diagnostics. Every hash was pinned again when the defaults took
//! the authors' readings (curiosity through the reward, counted over the episode; the
//! head reset to pitch 0; the motor reward on the winner after the move; actions
//! 11–14 relative to the fovea) and the memory file took its tried-action masks
//! (format version 2); the whole-file hashes once more when `metrics.csv` gained its
//! `actions` column, and stage 3's when the colour goal was measured again from
//! the start pose at pitch 0. Every hash was pinned again when the defaults took the
//! authors' motor rule (the winner at the edge toward the move), the top-down term
//! that can be missed (the winner's cell holds the goal), the move made judged under
//! clamp and the no-salience end after more than 5 steps, and `metrics.csv` gained its
//! `r_bonus` column. A change that moves any of them changes what a run computes.
//!
//! The renderer is pinned to GL (llvmpipe, present on every machine here): Vulkan
//! (lavapipe) rasterises some edge pixels differently, so its runs, deterministic in
//! themselves, have other bits.

#![allow(clippy::unwrap_used)]

use marta_e2e::{marta, repo, sha256, sha256_of_columns, temp};
use std::path::Path;

/// `metrics.csv` and `stage1.qmem` of `train configs/stage1.toml --episodes 20`.
const STAGE1_20: [(&str, &str); 2] = [
    (
        "metrics.csv",
        "18ceca8cc1de3c2606c603d3b8677a44549c5645043062555f112d62612020d8",
    ),
    (
        "stage1.qmem",
        "a11bfb07877d54d7b8b7fdcf5cc68e3fafb725ecf5600c69ad0125c7bf537e06",
    ),
];

/// The whole `metrics.csv` of the stage-1 run, diagnostic columns included.
const STAGE1_20_METRICS: [(&str, &str); 1] = [(
    "metrics.csv",
    "d137e7d1448b3cf3b46b23eba3d2fe25c09f228ad8d191aca14723ed66279a52",
)];

/// `metrics.csv` and `stage4.qmem` of `train configs/stage4.toml --episodes 10` (our
/// stage 4: the screen, the trace, the reacquisition), whole files, pinned when stage 4
/// was introduced.
const STAGE4_10: [(&str, &str); 2] = [
    (
        "metrics.csv",
        "c53619a122f3092ac2ed57767ccb091e9e7de438d2c7d6445d5d75aaa6f7017b",
    ),
    (
        "stage4.qmem",
        "eb86026635c3b832fda1297ac091c56cf9b3b656da5c54423c900231745d5a42",
    ),
];

/// Every stage folder's files of the default curriculum, seed 1 (stage 3 pinned with
/// the goals from the config).
const CURRICULUM: [(&str, &str); 10] = [
    (
        "stage1/metrics.csv",
        "b35bc60057a8ee737a31baeaa43ba40fb30effe91e0725fcbeb4f2abfe9cb27c",
    ),
    (
        "stage1/stage1.qmem",
        "e56e3082ec35c28057ff1bc82ba69a53abaea0a975ded49d95a47a46be5e340b",
    ),
    (
        "reuse-stage2/metrics.csv",
        "5f9168428396e72bb73f92389d95e7000450a114523d54aad8bc2db194d982d7",
    ),
    (
        "reuse-stage2/stage2.qmem",
        "795fdce734567d25f34fa4275a25c8bfecfdaa2522a807ff901becd4be0a5cc9",
    ),
    (
        "reuse-stage3/metrics.csv",
        "2312d0c2653514289e3697883138b02191b02ee281d7eab7b942302c7d5c5774",
    ),
    (
        "reuse-stage3/stage3.qmem",
        "c9e1b3d0ce95ff35b38bb6a9a6dca262612c89fb83929d1fd7bf5017bebcdadf",
    ),
    (
        "scratch-stage2/metrics.csv",
        "a7c9ce50f990e6bb6f5c0cee11f0315a24cbea5bf2dc7f3429827e04afe61b60",
    ),
    (
        "scratch-stage2/stage2.qmem",
        "ee757ee8129a629ac204250c5a2111e961fb3f20e57a16ff1438e1f755201aa9",
    ),
    (
        "scratch-stage3/metrics.csv",
        "fc444d1eb9915759cfcfb6bcf9d4ebaa6bbd20513eb69892ecd33133395a3df2",
    ),
    (
        "scratch-stage3/stage3.qmem",
        "f9e03d71315556c84b07b4f47d38d436bb26a81659cbbc90ee98781468743877",
    ),
];

/// The whole `metrics.csv` of each stage folder of the curriculum.
const CURRICULUM_METRICS: [(&str, &str); 5] = [
    (
        "stage1/metrics.csv",
        "9129a4929bfa8c95659f54a9adfdc05fcd1f894b3af6593c4353818a3b5a78d7",
    ),
    (
        "reuse-stage2/metrics.csv",
        "4c1e73dce3e42dfbdc75769bbaff9a6a42b9ac802d772c3eb2eaa5f36f3fc3c8",
    ),
    (
        "reuse-stage3/metrics.csv",
        "393bdedc9024342a2bb4d8d841aba6d917268646a92ed0af3f2b46c0948e4558",
    ),
    (
        "scratch-stage2/metrics.csv",
        "591b2314d41162afaf9a4409bec5f7f23f2f225426ff6791b85dacfa531c7902",
    ),
    (
        "scratch-stage3/metrics.csv",
        "2d49d7bdbf5ba20e2a40f35940cbd79cc6cb807758e9b832ca8a17f3194e21a8",
    ),
];

/// The columns every build since the first golden run has written.
const FIRST_COLUMNS: usize = 8;

/// Memory files by whole-file hash, `metrics.csv` by the hash of its first eight
/// columns; and each `metrics.csv` in `metrics` by its whole-file hash.
fn assert_hashes(dir: &Path, expected: &[(&str, &str)], metrics: &[(&str, &str)]) {
    for (file, hash) in expected {
        let p = dir.join(file);
        let got = if file.ends_with("metrics.csv") {
            sha256_of_columns(&p, FIRST_COLUMNS)
        } else {
            sha256(&p)
        };
        assert_eq!(&got, hash, "{} changed", p.display());
    }
    for (file, hash) in metrics {
        let p = dir.join(file);
        assert_eq!(&sha256(&p), hash, "{} changed", p.display());
    }
}

/// `train configs/stage<stage>.toml --episodes <episodes>` on `transport` (GL), into
/// a fresh folder.
fn train_on(stage: u8, episodes: u32, transport: &str) -> std::path::PathBuf {
    let out = temp("golden", &format!("s{stage}-{transport}"));
    let st = std::process::Command::new(marta())
        .env("MARTA_BACKEND", "gl")
        .args(["train"])
        .arg(repo(&format!("configs/stage{stage}.toml")))
        .args([
            "--episodes",
            &episodes.to_string(),
            "--transport",
            transport,
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    out
}

fn stage1_on(transport: &str) {
    let out = train_on(1, 20, transport);
    assert_hashes(&out, &STAGE1_20, &STAGE1_20_METRICS);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn stage1_20_episodes_inproc() {
    stage1_on("inproc");
}

#[test]
fn stage1_20_episodes_threads() {
    stage1_on("threads");
}

#[test]
fn stage1_20_episodes_processes() {
    stage1_on("processes");
}

#[test]
fn stage4_10_episodes_on_every_transport() {
    for transport in ["inproc", "threads", "processes"] {
        let out = train_on(4, 10, transport);
        for (file, hash) in STAGE4_10 {
            assert_eq!(sha256(&out.join(file)), hash, "{transport}: {file} changed");
        }
        std::fs::remove_dir_all(&out).unwrap();
    }
}

/// Runs the default curriculum with its stage files on `transport` (with `episodes`
/// per stage when given) into `<out>/run`.
fn run_curriculum(out: &Path, transport: &str, episodes: Option<u32>) -> std::path::PathBuf {
    std::fs::create_dir_all(out).unwrap();
    let text = std::fs::read_to_string(repo("configs/curriculum.toml")).unwrap();
    let mut cfg: toml_edit::DocumentMut = text.parse().unwrap();
    cfg["transport"] = toml_edit::value(transport);
    let stages: toml_edit::Array = (1..=3)
        .map(|k| {
            repo(&format!("configs/stage{k}.toml"))
                .display()
                .to_string()
        })
        .collect();
    cfg["stages"] = toml_edit::value(stages);
    let file = out.join("curriculum.toml");
    std::fs::write(&file, cfg.to_string()).unwrap();
    let mut c = std::process::Command::new(marta());
    c.env("MARTA_BACKEND", "gl").arg("curriculum").arg(&file);
    if let Some(e) = episodes {
        c.args(["--episodes", &e.to_string()]);
    }
    let st = c.arg("--out").arg(out.join("run")).status().unwrap();
    assert!(st.success());
    out.join("run")
}

/// The whole default curriculum on the main job's transport gives the pinned bits.
/// (Each full curriculum costs two minutes of both cores; the other transports are
/// held to the same bits by the shortened curriculum below and the 20-episode runs
/// above.)
#[test]
fn default_curriculum_processes() {
    let out = temp("golden", "curriculum-processes");
    assert_hashes(
        &run_curriculum(&out, "processes", None),
        &CURRICULUM,
        &CURRICULUM_METRICS,
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// Every stage of both arms gives the same files on every transport.
#[test]
fn a_shortened_curriculum_has_the_same_bits_on_every_transport() {
    let files = |run: &Path| -> Vec<(String, Vec<u8>)> {
        CURRICULUM
            .iter()
            .map(|(f, _)| (f.to_string(), std::fs::read(run.join(f)).unwrap()))
            .collect()
    };
    let mut seen = Vec::new();
    for transport in ["inproc", "threads", "processes"] {
        let out = temp("golden", &format!("short-{transport}"));
        seen.push((transport, files(&run_curriculum(&out, transport, Some(20)))));
        std::fs::remove_dir_all(&out).unwrap();
    }
    for (t, f) in &seen[1..] {
        for ((name, a), (_, b)) in seen[0].1.iter().zip(f) {
            assert!(a == b, "{name} differs between inproc and {t}");
        }
    }
}
