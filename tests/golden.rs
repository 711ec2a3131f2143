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
//! the start pose at pitch 0. A change that moves any of them changes what a run computes.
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
        "f3c53b428d979e2ab2d4d465a13fc71a39c3c1b0ec41dd6feea36c6e2b67d357",
    ),
    (
        "stage1.qmem",
        "05849e6772cf71cf8b4e9932b6526312e7e253d3265d299c3f6f3a94231ed18f",
    ),
];

/// The whole `metrics.csv` of the stage-1 run, diagnostic columns included.
const STAGE1_20_METRICS: [(&str, &str); 1] = [(
    "metrics.csv",
    "7277d9334ada5b17f82500c23af6753c33b9bc4e5a52f8a7f510a7a4847a6117",
)];

/// Every stage folder's files of the default curriculum, seed 1 (stage 3 pinned with
/// the goals from the config).
const CURRICULUM: [(&str, &str); 10] = [
    (
        "stage1/metrics.csv",
        "c5f360a7371b9d3b9298fa85c12e6f7f986fb7640075b94288f57893fffdff15",
    ),
    (
        "stage1/stage1.qmem",
        "a6d8340f85a39640c753ef9f6d62d79b67b63e82a363e11f05c436a63c6fb115",
    ),
    (
        "reuse-stage2/metrics.csv",
        "ef90d4683f7dc9227679752f03a9623876354f9f8160bc5d2c2ce71542789713",
    ),
    (
        "reuse-stage2/stage2.qmem",
        "afcbba75205eeea75b447386279f5c67e4907c8e48fedbaf60d113f7fd016c35",
    ),
    (
        "reuse-stage3/metrics.csv",
        "9dba0d9ef17939cdf11e4e89a86d18e293f2d62a37c7d0a1573b1fc6a1960f65",
    ),
    (
        "reuse-stage3/stage3.qmem",
        "202908a2e6e07a7ca668d82be497e8029bdfacdf653d0e9bc088b5ab2b09663e",
    ),
    (
        "scratch-stage2/metrics.csv",
        "54561e2306f57e7f8179732bd278784a398a512860e3e50fcddbfdef99bdab06",
    ),
    (
        "scratch-stage2/stage2.qmem",
        "2dabeccd71346794c1fb63f6d6cf001f1a9092a154888c46726eb084c2c9935a",
    ),
    (
        "scratch-stage3/metrics.csv",
        "d85d84d12433eda685ce1202a55f8d02f9c3a24afdee71caa9a838a74069ed79",
    ),
    (
        "scratch-stage3/stage3.qmem",
        "662ea951ad9faad4a2b2d78a00e86a46bcec1eec126fc3554c1a445adcfa5e13",
    ),
];

/// The whole `metrics.csv` of each stage folder of the curriculum.
const CURRICULUM_METRICS: [(&str, &str); 5] = [
    (
        "stage1/metrics.csv",
        "2da6534dd3aad7bb28998444a825eb384feba3c887903dab294ffa37fea0d1e9",
    ),
    (
        "reuse-stage2/metrics.csv",
        "5667b92adafc0b1e18139bc9e8074e84fcd175db47c77f3ff3fcdf2a136db88d",
    ),
    (
        "reuse-stage3/metrics.csv",
        "9173a314fb9d48df0c6d19aa78332f64527d62b096bd6aab444f7fa265798c72",
    ),
    (
        "scratch-stage2/metrics.csv",
        "f3684504827c1f1e75ab94f55c4b6e1aec22d95c2e9204d83cbdceaa3d2d1232",
    ),
    (
        "scratch-stage3/metrics.csv",
        "c733de8e8a792c8e53309f73b5e739a39d74da6020f333bb8612ee05386b7430",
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

fn stage1_on(transport: &str) {
    let out = temp("golden", &format!("s1-{transport}"));
    let st = std::process::Command::new(marta())
        .env("MARTA_BACKEND", "gl")
        .args(["train"])
        .arg(repo("configs/stage1.toml"))
        .args(["--episodes", "20", "--transport", transport, "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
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
