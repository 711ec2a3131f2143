//! The network learner end to end: the same bits on every transport, a `kill -9` of
//! cognition survived bit for bit (the network and its replay are in the checkpoint),
//! reuse across stages, and bad network files refused with exit 2, naming the file.

#![allow(clippy::unwrap_used)]

use marta_e2e::{actor_pid, repo, rows, wait_for};
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::Duration;

/// Every run here uses the network learner, with short episodes to keep it quick.
const NETWORK: [&str; 4] = [
    "--set",
    "cognition.learner=network",
    "--set",
    "cognition.max_steps=60",
];

fn temp(name: &str) -> PathBuf {
    marta_e2e::temp("network", name)
}

/// `marta train <stage file> --episodes n --transport t --out out` with the network.
fn train(stage: &str, out: &Path, transport: &str, episodes: u32, extra: &[&str]) -> Child {
    marta_e2e::spawn_run(
        Command::new(marta_e2e::marta())
            .arg("train")
            .arg(repo(&format!("configs/{stage}.toml")))
            .args([
                "--episodes",
                &episodes.to_string(),
                "--transport",
                transport,
            ])
            .arg("--out")
            .arg(out)
            .args(NETWORK)
            .args(extra),
    )
}

/// The run's metrics and memory file.
fn files(dir: &Path, stage: u8) -> (String, Vec<u8>) {
    (
        std::fs::read_to_string(dir.join("metrics.csv")).unwrap(),
        std::fs::read(dir.join(format!("stage{stage}.qmem"))).unwrap(),
    )
}

#[test]
fn a_network_run_gives_the_same_files_on_every_transport() {
    let mut runs = Vec::new();
    for t in ["inproc", "threads", "processes"] {
        let dir = temp(&format!("transport-{t}"));
        marta_e2e::finish_ok(train("stage1", &dir, t, 3, &[]));
        runs.push((t, files(&dir, 1)));
    }
    let (_, reference) = &runs[0];
    assert_eq!(reference.0.lines().count(), 4);
    assert!(reference.1.starts_with(b"MARTAQN"), "a network file");
    for (t, f) in &runs[1..] {
        assert!(f == reference, "{t} differs from inproc");
    }
}

#[test]
fn kill_9_of_cognition_with_the_network_is_survived_bit_for_bit() {
    let episodes = 6;
    let clean = temp("crash-ref");
    marta_e2e::finish_ok(train("stage1", &clean, "inproc", episodes, &[]));
    let out = temp("crash");
    let child = train("stage1", &out, "processes", episodes, &[]);
    wait_for("two episodes", Duration::from_secs(120), || rows(&out) >= 2);
    let pid = actor_pid(child.id(), "cognition").expect("the actor runs");
    let killed = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let during = rows(&out);
    let log = marta_e2e::finish_ok(child);
    assert!(during < episodes as usize, "the kill came after the run");
    assert!(log.contains("restarting from the last checkpoint"), "{log}");
    assert!(
        files(&out, 1) == files(&clean, 1),
        "the resumed run differs from the uninterrupted one"
    );
}

#[test]
fn a_stage_two_network_reuses_stage_one_and_stage_three_grows_to_seventeen_actions() {
    let s1 = temp("reuse-1");
    marta_e2e::finish_ok(train("stage1", &s1, "inproc", 2, &[]));
    let s2 = temp("reuse-2");
    let from1 = s1.join("stage1.qmem");
    let from1 = from1.to_str().unwrap();
    marta_e2e::finish_ok(train("stage2", &s2, "inproc", 2, &["--from", from1]));
    let s3 = temp("reuse-3");
    let from2 = s2.join("stage2.qmem");
    let from2 = from2.to_str().unwrap();
    marta_e2e::finish_ok(train("stage3", &s3, "inproc", 2, &["--from", from2]));
    let m = marta_cognition::Memory::load_for_stage(
        &s3.join("stage3.qmem"),
        marta_cognition::Stage::Three,
    )
    .unwrap();
    assert_eq!(m.actions(), 17);
}

/// `train stage2 --from bad` with the network: the exit code and the message.
fn refuse(bad: &Path) -> (Option<i32>, String) {
    let out = train(
        "stage2",
        &temp("refused"),
        "inproc",
        1,
        &["--from", bad.to_str().unwrap()],
    );
    let o = marta_e2e::finish(out, marta_e2e::CHILD_LIMIT);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_truncated_or_corrupt_network_file_is_exit_2_naming_the_file() {
    let run = temp("bad-files");
    marta_e2e::finish_ok(train("stage1", &run, "inproc", 1, &[]));
    let bytes = std::fs::read(run.join("stage1.qmem")).unwrap();
    let truncated = run.join("truncated.qmem");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let mut flipped = bytes.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 0x40;
    let corrupt = run.join("corrupt.qmem");
    std::fs::write(&corrupt, &flipped).unwrap();
    for bad in [&truncated, &corrupt] {
        let (code, err) = refuse(bad);
        let name = bad.file_name().unwrap().to_str().unwrap();
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(name), "{err}");
    }
}

#[test]
fn a_table_run_from_a_network_file_is_exit_2_naming_the_file_before_writing() {
    let run = temp("kind-net");
    marta_e2e::finish_ok(train("stage1", &run, "inproc", 1, &[]));
    let net = run.join("stage1.qmem");
    let out = temp("kind-table");
    let o = Command::new(marta_e2e::marta())
        .arg("train")
        .arg(repo("configs/stage2.toml"))
        .args(["--episodes", "1", "--from", net.to_str().unwrap()])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("stage1.qmem") && err.contains("cognition.learner"),
        "{err}"
    );
    assert!(!out.join("metrics.csv").exists(), "nothing was written");
}
