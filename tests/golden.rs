//! Golden bits: the default curriculum (seed 1, on the main job's transport) and a
//! 20-episode stage-1 run (on every transport) give these very `metrics.csv` and memory
//! files, and a shortened curriculum gives the same files on every transport. The hashes of the stage-1
//! and stage-2 memory files and of their first eight `metrics.csv` columns were
//! recorded with the build before the actor graph and the shared vocabulary were
//! introduced. Stage 3 was pinned again when volition's goals became fixed by the
//! config (the Pioneer's red as rendered, 1.5 m, the centre) instead of following the
//! winner. The whole-file hashes of `metrics.csv` were pinned when the `r_curiosity`
//! column joined the diagnostics. A change that moves any of them changes what a run
//! computes.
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
        "ea799d844752b1ef3a739fff5b2f1edaaf7f359b354debe3cea4f0d4aed0b6a3",
    ),
    (
        "stage1.qmem",
        "e5857a3adf8d8f1184d318acbdf8f5cbb0578cb038def4d3322fd356d106064e",
    ),
];

/// The whole `metrics.csv` of the stage-1 run, diagnostic columns included.
const STAGE1_20_METRICS: [(&str, &str); 1] = [(
    "metrics.csv",
    "42dfaffff7d673ab7df2885a030f8a7a16fffba09906efc0782dd8a518a45de2",
)];

/// Every stage folder's files of the default curriculum, seed 1 (stage 3 pinned with
/// the goals from the config).
const CURRICULUM: [(&str, &str); 10] = [
    (
        "stage1/metrics.csv",
        "afa91eb4f19b4e7adb4f7d87e7b3aaf836905bd064ab73728723c0f5bbdd11fe",
    ),
    (
        "stage1/stage1.qmem",
        "f7d1aaed68ba26ec73940637ad335456560bc7a829ac557c43ad19cae69608bf",
    ),
    (
        "reuse-stage2/metrics.csv",
        "c723a48454828129a349fa55251791aeb7c4a5c4228565b9343078367aa75bda",
    ),
    (
        "reuse-stage2/stage2.qmem",
        "05c71c21ff3735aaac01451c6e47a227ee06cbdf83c6cc4dc4ef9a8234515719",
    ),
    (
        "reuse-stage3/metrics.csv",
        "bda65e08f89803885a9d5f9635fe285089e6e030eed50e6503ce4aae181f11a0",
    ),
    (
        "reuse-stage3/stage3.qmem",
        "dd8131b787f7d0cb39edf9b706da01f722475b6140546f759360b5449c5da23d",
    ),
    (
        "scratch-stage2/metrics.csv",
        "1742a875218952d694e404b09b80fa96d5b01d2d5e7a0a8ad7e209ce3adfb205",
    ),
    (
        "scratch-stage2/stage2.qmem",
        "955c5b7bbd8c4a18f8f16fc2ede4064743429191bab4ec2af080bf1d11abe216",
    ),
    (
        "scratch-stage3/metrics.csv",
        "80b8d7a4c3f70b5fc892b0ec7ffe683693515ab1b00679411a49f82317c3041e",
    ),
    (
        "scratch-stage3/stage3.qmem",
        "81436a6ac441b5dc4962e43e91e3df405e145252a81a3fff54ccc22029742ed6",
    ),
];

/// The whole `metrics.csv` of each stage folder of the curriculum.
const CURRICULUM_METRICS: [(&str, &str); 5] = [
    (
        "stage1/metrics.csv",
        "98955e63b0e89852a46e35f004e6e004101fada3e17e5e841fc1ad45e71dccbc",
    ),
    (
        "reuse-stage2/metrics.csv",
        "4eb04f5195757b0aa7a1b292756d9e9f9f551141de11e6416a86363c95c360e5",
    ),
    (
        "reuse-stage3/metrics.csv",
        "19db3570d09042d10099340224b5b863cb427e1d928af2e07435adebbbcd044d",
    ),
    (
        "scratch-stage2/metrics.csv",
        "9217b365c01c5d2b0a69f4122ed452a7ab8af2d595967da7131fadcbc1787d92",
    ),
    (
        "scratch-stage3/metrics.csv",
        "afb2cd2c8dc82ac217e3563a5d8b03fea3e903c2baacd233a19b31fde2ac323c",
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
