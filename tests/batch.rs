//! Training in batches: many runs in one process, their worlds stepped together, give
//! the very files of the same runs trained apart; runs of different stages share a
//! batch, runs of different cameras train in batches of their own, and bad batch
//! settings are exit 2.

#![allow(clippy::unwrap_used)]

use marta_app::running::batch::{BatchRun, train};
use marta_app::store::config::StageConfig;
use marta_e2e::{marta, repo, temp};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The files of a stage folder that a run computes (not its wall-clock figures).
const STAGE_FILES: [&str; 2] = ["metrics.csv", "config.toml"];

/// Every stage folder's files of `run`, by relative path.
fn stage_files(run: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for (dir, stage) in [
        ("stage1", 1),
        ("reuse-stage2", 2),
        ("reuse-stage3", 3),
        ("scratch-stage2", 2),
        ("scratch-stage3", 3),
    ] {
        let memory = format!("stage{stage}.qmem");
        for f in STAGE_FILES.iter().copied().chain([memory.as_str()]) {
            let p = run.join(dir).join(f);
            let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            out.push((format!("{dir}/{f}"), bytes));
        }
    }
    out
}

/// Checks that seeds 1..=`seeds` of two multi-seed runs have the same stage files.
fn same_stage_files(a: &Path, b: &Path, seeds: u32, how: &str) {
    for seed in 1..=seeds {
        let dir = format!("seed-{seed}");
        let (x, y) = (stage_files(&a.join(&dir)), stage_files(&b.join(&dir)));
        assert_eq!(x.len(), y.len());
        for ((name, p), (_, q)) in x.iter().zip(&y) {
            assert!(p == q, "seed {seed}: {name} differs {how}");
        }
    }
}

fn curriculum(out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(marta())
        .env("MARTA_BACKEND", "gl")
        .arg("curriculum")
        .arg(repo("configs/curriculum.toml"))
        .args(["--episodes", "5", "--seeds", "3", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_batched_training_of_3_seeds_is_byte_identical_to_3_separate_runs() {
    let base = temp("batch", "seeds");
    let apart = base.join("apart");
    let together = base.join("together");
    let o = curriculum(&apart, &["--transport", "inproc"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = curriculum(&together, &["--batch", "3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_stage_files(&apart, &together, 3, "between apart and batched");
    for seed in 1..=3 {
        assert!(together.join(format!("seed-{seed}/claims.md")).exists());
    }
    assert!(together.join("summary.md").exists());
    std::fs::remove_dir_all(&base).unwrap();
}

/// Ctrl-C during a batched curriculum stops every run between episodes (exit 130), and
/// `--resume` finishes them into the files of an uninterrupted batched run.
#[test]
fn a_batched_curriculum_stopped_by_ctrl_c_resumes_to_the_same_files() {
    let base = temp("batch", "resume");
    let (whole, stopped) = (base.join("whole"), base.join("stopped"));
    let run = |out: &Path, extra: &[&str]| {
        let mut c = Command::new(marta());
        c.env("MARTA_BACKEND", "gl")
            .arg("curriculum")
            .arg(repo("configs/curriculum.toml"))
            .args(["--episodes", "4", "--seeds", "2", "--batch", "2", "--out"])
            .arg(out)
            .args(extra)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped());
        c
    };
    let o = run(&whole, &[]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let child = run(&stopped, &[]).spawn().unwrap();
    let first = stopped.join("seed-1").join("stage1");
    marta_e2e::wait_for("a first episode", marta_e2e::CHILD_LIMIT, || {
        marta_e2e::rows(&first) >= 1
    });
    marta_e2e::interrupt(child);
    assert!(marta_e2e::rows(&first) < 4, "the stop came after stage 1");
    let o = run(&stopped, &["--resume"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_stage_files(&whole, &stopped, 2, "after the resume");
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn bad_batch_settings_are_exit_2_with_a_message() {
    let base = temp("batch", "bad");
    for (args, says) in [
        (&["--batch", "0"][..], "batch = 0"),
        (&["--batch", "65"][..], "batch = 65"),
        (
            &["--batch", "2", "--transport", "processes"][..],
            "transport",
        ),
    ] {
        let o = curriculum(&base.join("x"), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let o = Command::new(marta())
        .arg("curriculum")
        .arg(repo("configs/curriculum.toml"))
        .args(["--batch", "2", "--out"])
        .arg(base.join("y"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seeds"));
    let _ = std::fs::remove_dir_all(&base);
}

fn stage(n: u8, seed: u64, episodes: u32) -> StageConfig {
    let mut c = StageConfig::load(&repo(&format!("configs/stage{n}.toml"))).unwrap();
    c.training.seed = seed;
    c.training.episodes = episodes;
    c.render.backend = marta_sim::Backend::Gl;
    c
}

fn run(cfg: StageConfig, out: PathBuf) -> BatchRun {
    BatchRun {
        cfg,
        out,
        from: None,
        resume: false,
    }
}

/// Stages 1 and 3 in one batch (other worlds and actions; stage 3 given stage 1's
/// camera), against each run trained alone.
#[test]
fn runs_of_different_stages_share_a_batch_and_keep_their_bits() {
    let base = temp("batch", "stages");
    let first = stage(1, 4, 6);
    let mut third = stage(3, 9, 6);
    third.camera = first.camera.clone();
    let cfgs = [first, third];
    let batch: Vec<_> = cfgs
        .iter()
        .enumerate()
        .map(|(k, c)| run(c.clone(), base.join(format!("batch-{k}"))))
        .collect();
    let outcomes = train(&batch, batch.len()).unwrap();
    assert_eq!(outcomes.len(), 2);
    for (k, c) in cfgs.iter().enumerate() {
        let alone = base.join(format!("alone-{k}"));
        marta_app::running::train::run(c, &alone, None).unwrap();
        for f in ["metrics.csv", &format!("stage{}.qmem", c.stage)] {
            let a = std::fs::read(alone.join(f)).unwrap();
            let b = std::fs::read(base.join(format!("batch-{k}")).join(f)).unwrap();
            assert!(a == b, "stage {}: {f} differs", c.stage);
        }
    }
    std::fs::remove_dir_all(&base).unwrap();
}

/// Four runs of different lengths through two worlds: when a run ends, the next takes
/// its world at once, and every run's files are those of the run trained alone.
#[test]
fn runs_queued_through_fewer_worlds_take_the_next_free_one_and_keep_their_bits() {
    let base = temp("batch", "queue");
    let cfgs = [
        stage(1, 3, 2),
        stage(1, 5, 6),
        stage(1, 7, 3),
        stage(1, 8, 1),
    ];
    let queue: Vec<_> = cfgs
        .iter()
        .enumerate()
        .map(|(k, c)| run(c.clone(), base.join(format!("queue-{k}"))))
        .collect();
    let outcomes = train(&queue, 2).unwrap();
    assert_eq!(outcomes.len(), 4);
    for (k, c) in cfgs.iter().enumerate() {
        let alone = base.join(format!("alone-{k}"));
        marta_app::running::train::run(c, &alone, None).unwrap();
        for f in ["metrics.csv", "stage1.qmem"] {
            let a = std::fs::read(alone.join(f)).unwrap();
            let b = std::fs::read(base.join(format!("queue-{k}")).join(f)).unwrap();
            assert!(a == b, "run {k}: {f} differs");
        }
        assert_eq!(
            outcomes[k].episodes.len() as u32,
            c.training.episodes,
            "run {k}"
        );
    }
    std::fs::remove_dir_all(&base).unwrap();
}

/// Runs of two cameras (stages 1 and 2 as they are: 64² and 128²) train in batches
/// of their own, whether both are under way at once (two worlds) or the second waits
/// for the first's world (one), and each keeps the files of the run trained alone.
#[test]
fn runs_of_two_resolutions_train_in_batches_of_their_own_and_keep_their_bits() {
    let base = temp("batch", "mixed");
    let cfgs = [stage(1, 1, 2), stage(2, 1, 2)];
    for (k, c) in cfgs.iter().enumerate() {
        marta_app::running::train::run(c, &base.join(format!("alone-{k}")), None).unwrap();
    }
    for width in [2, 1] {
        let runs: Vec<_> = cfgs
            .iter()
            .enumerate()
            .map(|(k, c)| run(c.clone(), base.join(format!("{width}-{k}"))))
            .collect();
        let outcomes = train(&runs, width).unwrap();
        assert_eq!(outcomes.len(), 2);
        for (k, c) in cfgs.iter().enumerate() {
            for f in ["metrics.csv", &format!("stage{}.qmem", c.stage)] {
                let a = std::fs::read(base.join(format!("alone-{k}")).join(f)).unwrap();
                let b = std::fs::read(base.join(format!("{width}-{k}")).join(f)).unwrap();
                assert!(a == b, "{width} worlds, stage {}: {f} differs", c.stage);
            }
        }
    }
    std::fs::remove_dir_all(&base).unwrap();
}
