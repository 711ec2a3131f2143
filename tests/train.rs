//! Training through the codelets in lockstep: determinism, the run folder, bad input.

#![allow(clippy::unwrap_used)]

use marta_e2e::repo;

use marta_app::running::train;
use marta_app::store::config::StageConfig;
use marta_attention::codelet::AttentionCodelet;
use marta_cognition::memory::ProceduralMemory;
use marta_runtime::messages::{
    AttentionControl, Body, Command, CommandKind, Frame, Message, Salience,
};
use marta_runtime::{Codelet, CodeletError, MessageError};
use marta_sim::codelet::SimCodelet;
use std::path::{Path, PathBuf};
use std::process::Command as Process;

fn temp(name: &str) -> PathBuf {
    marta_e2e::temp("train", name)
}

fn stage(n: u8, episodes: u32) -> StageConfig {
    let mut c = StageConfig::load(&repo(&format!("configs/stage{n}.toml"))).unwrap();
    c.training.episodes = episodes;
    c
}

/// `marta curriculum configs/curriculum.toml --out <out>` with `extra` arguments.
fn curriculum(out: &Path, extra: &[&str]) -> std::process::Output {
    Process::new(marta_e2e::marta())
        .arg("curriculum")
        .arg(repo("configs/curriculum.toml"))
        .arg("--out")
        .arg(out)
        .args(extra)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

/// The lines of metrics.csv.
fn metrics(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

#[test]
fn a_repeated_run_gives_the_same_metrics_and_memory() {
    let cfg = stage(1, 4);
    let (a, b) = (temp("rep-a"), temp("rep-b"));
    let oa = train::run(&cfg, &a, None).unwrap();
    let ob = train::run(&cfg, &b, None).unwrap();
    assert_eq!(oa.episodes, ob.episodes);
    assert_eq!(metrics(&a), metrics(&b));
    assert_eq!(metrics(&a).len(), 5);
    assert_eq!(
        std::fs::read(&oa.memory).unwrap(),
        std::fs::read(&ob.memory).unwrap()
    );
    let m = ProceduralMemory::load(&oa.memory).unwrap();
    assert!(m.len() > 5 && m.actions() == 10 && m.stage() == marta_vocab::Stage::One);
    // Another seed gives another run.
    let mut other = cfg.clone();
    other.training.seed = 2;
    let oc = train::run(&other, &temp("rep-c"), None).unwrap();
    assert_ne!(oa.episodes, oc.episodes);
}

#[test]
fn stage_3_starts_from_a_stage_2_memory_and_grows_it() {
    let s2 = train::run(&stage(2, 2), &temp("s2"), None).unwrap();
    let before = ProceduralMemory::load(&s2.memory).unwrap();
    let mut cfg = stage(3, 1);
    cfg.camera.width = 64; // keep the test quick
    cfg.camera.height = 64;
    let s3 = train::run(&cfg, &temp("s3"), Some(&s2.memory)).unwrap();
    let after = ProceduralMemory::load(&s3.memory).unwrap();
    assert_eq!(after.actions(), 17);
    assert!(after.len() >= before.len());
    assert!(before.states().iter().all(|s| after.row(*s).is_some()));
}

#[test]
fn train_cli_writes_the_run_folder_and_rejects_bad_memory_files() {
    let exe = marta_e2e::marta();
    let out = temp("cli");
    let st = Process::new(exe)
        .args([
            "train",
            repo("configs/stage1.toml").to_str().unwrap(),
            "--episodes",
            "2",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(out.join("config.toml").exists() && out.join("stage1.qmem").exists());
    StageConfig::load(&out.join("config.toml")).unwrap();
    // A missing --from file, and a stage-3 memory used in stage 1: exit 2, named.
    let missing = Process::new(exe)
        .args([
            "train",
            repo("configs/stage1.toml").to_str().unwrap(),
            "--from",
            "/nonexistent/m.qmem",
            "--out",
            temp("cli2").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/m.qmem"));
    let mut m = ProceduralMemory::load(&out.join("stage1.qmem")).unwrap();
    m.grow(marta_vocab::Stage::Three, 17);
    let s3 = out.join("s3.qmem");
    m.save(&s3).unwrap();
    let wrong = Process::new(exe)
        .args([
            "train",
            repo("configs/stage1.toml").to_str().unwrap(),
            "--from",
            s3.to_str().unwrap(),
            "--out",
            temp("cli3").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(wrong.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&wrong.stderr).contains("s3.qmem"));
}

#[test]
fn the_sim_codelet_resets_and_steps() {
    let cfg = stage(1, 1).sim();
    let mut sim = SimCodelet::new(&cfg).unwrap();
    let mut cmd = Box::new(Command::begin(1, 4));
    let mut frame = Frame::boxed();
    let mut body = Body::boxed();
    sim.process(&cmd, (&mut frame, &mut body)).unwrap();
    assert_eq!((frame.width, frame.height, frame.header.step), (64, 64, 0));
    assert!(frame.header.begins_episode() && body.header.begins_episode());
    assert_eq!(frame.check_all(), Ok(()));
    let yaw0 = frame.yaw;
    cmd.kind = CommandKind::Step as u32;
    cmd.stamp(1, 0);
    cmd.yaw_delta = 0.1;
    sim.process(&cmd, (&mut frame, &mut body)).unwrap();
    assert_eq!(frame.header.step, 1);
    assert!(!frame.header.begins_episode());
    assert_eq!(body.yaw, frame.yaw);
    cmd.kind = 7;
    let err = sim.process(&cmd, (&mut frame, &mut body)).unwrap_err();
    assert!(
        err.to_string().contains("CommandKind: no such code 7"),
        "{err}"
    );
    assert!(
        (frame.yaw - (yaw0 + 0.1)).abs() < 0.02,
        "{} vs {}",
        frame.yaw,
        yaw0 + 0.1
    );
}

#[test]
fn a_message_with_the_wrong_version_is_rejected_by_the_codelet() {
    let mut att = AttentionCodelet::new(&Default::default()).unwrap();
    let mut frame = Frame::boxed();
    frame.width = 64;
    frame.height = 64;
    frame.stamp(1, 0);
    frame.header.version += 1;
    let mut control = AttentionControl::boxed();
    control.stamp(1, 0);
    let mut out = Salience::boxed();
    let err = att.process((&frame, &control), &mut out).unwrap_err();
    assert!(
        matches!(err, CodeletError::Message(MessageError::Version { .. })),
        "{err}"
    );
    frame.stamp(1, 0);
    control.header.size = 3;
    let err = att.process((&frame, &control), &mut out).unwrap_err();
    assert!(
        matches!(err, CodeletError::Message(MessageError::Size { .. })),
        "{err}"
    );
}

#[test]
fn a_bad_code_in_a_message_is_an_error_not_a_default() {
    let mut att = AttentionCodelet::new(&Default::default()).unwrap();
    let mut frame = Frame::boxed();
    (frame.width, frame.height) = (64, 64);
    frame.stamp(1, 0);
    let mut out = Salience::boxed();
    let mut control = Box::new(AttentionControl::initial(1, 1.0));
    control.emphasis = 9;
    let err = att.process((&frame, &control), &mut out).unwrap_err();
    assert_eq!(
        err.to_string(),
        "marta::AttentionControl.emphasis: Emphasis: no such code 9"
    );
    control.emphasis = 0;
    control.goal_region = 5;
    let err = att.process((&frame, &control), &mut out).unwrap_err();
    assert!(
        err.to_string()
            .contains("goal_region: Region: no such code 5"),
        "{err}"
    );
    // A frame whose dimensions do not fit its buffers is refused, not sliced.
    control.goal_region = 4;
    (frame.width, frame.height) = (1024, 1024);
    let err = att.process((&frame, &control), &mut out).unwrap_err();
    assert!(
        matches!(err, CodeletError::Message(MessageError::Dimensions { .. })),
        "{err}"
    );
}

#[test]
fn a_shortened_curriculum_runs_end_to_end_through_the_cli() {
    let out = temp("curriculum");
    let st = curriculum(&out, &["--episodes", "2"]);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for (dir, stage, actions) in [
        ("stage1", 1, 10),
        ("reuse-stage2", 2, 10),
        ("reuse-stage3", 3, 17),
        ("scratch-stage2", 2, 10),
        ("scratch-stage3", 3, 17),
    ] {
        let d = out.join(dir);
        assert_eq!(metrics(&d).len(), 3, "{dir}");
        let m = ProceduralMemory::load(&d.join(format!("stage{stage}.qmem"))).unwrap();
        assert_eq!(m.actions(), actions, "{dir}");
        StageConfig::load(&d.join("config.toml")).unwrap();
    }
    // The main job ends with its figures and claims.
    for f in [
        "plots/results.png",
        "plots/actions.png",
        "plots/panel.png",
        "claims.md",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let stdout = String::from_utf8_lossy(&st.stdout);
    assert!(
        stdout.contains("claims.md") && stdout.contains("| 8 |"),
        "{stdout}"
    );
    // Reuse carries the rows forward; scratch starts empty.
    let s1 = ProceduralMemory::load(&out.join("stage1/stage1.qmem")).unwrap();
    let r2 = ProceduralMemory::load(&out.join("reuse-stage2/stage2.qmem")).unwrap();
    assert!(s1.states().iter().all(|s| r2.row(*s).is_some()));
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert_eq!(
        summary
            .lines()
            .filter(|l| l.starts_with("| reuse")
                || l.starts_with("| scratch")
                || l.starts_with("| both"))
            .count(),
        5
    );
}

#[test]
fn a_curriculum_with_a_missing_stage_file_is_exit_2() {
    let dir = temp("badcur");
    std::fs::create_dir_all(&dir).unwrap();
    let cur = dir.join("c.toml");
    std::fs::write(
        &cur,
        "stages = [\"nope1.toml\", \"stage2.toml\", \"stage3.toml\"]\n",
    )
    .unwrap();
    let st = Process::new(marta_e2e::marta())
        .args(["curriculum", cur.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("nope1.toml"));
    std::fs::write(&cur, "stagez = []\n").unwrap();
    let st = Process::new(marta_e2e::marta())
        .args(["curriculum", cur.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("stagez"));
}

#[test]
fn validation_runs_on_a_curriculum_and_rejects_bad_input() {
    let out = temp("validate");
    let st = curriculum(&out, &["--episodes", "2"]);
    assert!(st.status.success());
    let v = Process::new(marta_e2e::marta())
        .args([
            "validate",
            out.to_str().unwrap(),
            "--episodes",
            "2",
            "--scenarios",
            repo("configs/validate").to_str().unwrap(),
        ])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    let printed = String::from_utf8_lossy(&v.stdout);
    let table = std::fs::read_to_string(out.join("validation.md")).unwrap();
    // Every named column, printed and written.
    for text in [&*printed, &table] {
        for column in [
            "judged on",
            "threshold",
            "learned [95%]",
            "random",
            "stage 1 memory",
            "stage 2 memory",
            "still (reference)",
            "unseen",
            "difference [95%]",
            "verdict",
            "gaze error (°)",
            "synchrony",
        ] {
            assert!(text.contains(column), "{column} missing: {text}");
        }
    }
    for exp in ["1A", "1B", "1C", "2A", "2B", "2C", "3A", "3B"] {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("| {exp} |")))
            .unwrap_or_else(|| panic!("{exp} missing"));
        assert!(row.contains("expected"), "{row}");
    }
    // 2A and 3A ran the earlier stages' memories beside the learned one.
    for (exp, policy) in [
        ("2A", "stage 1 memory"),
        ("3A", "stage 1 memory"),
        ("3A", "stage 2 memory"),
    ] {
        assert!(
            table.contains(&format!("| {exp} | {policy} | 2 |")),
            "{exp} {policy}: {table}"
        );
    }
    // The baselines ran beside the learned memory, on the same scenarios.
    let rows = marta_app::running::validate::read_rows(&out.join("validation.csv")).unwrap();
    assert_eq!(rows.len(), 8);
    assert!(
        rows.iter()
            .all(|r| r.unseen.is_finite() && !r.judged.is_empty()),
        "{rows:?}"
    );
    assert!(
        rows.iter()
            .any(|r| r.learned.is_finite() && r.random.is_finite() && r.still.is_finite()),
        "{rows:?}"
    );
    for args in [
        vec!["validate", "/nonexistent/run"],
        vec!["validate", out.to_str().unwrap(), "--experiment", "9Z"],
    ] {
        let mut a = args.clone();
        let scen = repo("configs/validate");
        a.extend(["--scenarios", scen.to_str().unwrap()]);
        let bad = Process::new(marta_e2e::marta()).args(&a).output().unwrap();
        assert_eq!(
            bad.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&bad.stderr)
        );
    }
}

#[test]
fn a_bad_scenario_file_is_exit_2_naming_the_file_and_the_key() {
    let dir = temp("bad-scenario");
    let source = dir.join("run");
    std::fs::create_dir_all(&source).unwrap();
    let stage = repo("configs/stage1.toml");
    let good = std::fs::read_to_string(repo("configs/validate/1B.toml"))
        .unwrap()
        .replace("\"../stage1.toml\"", &format!("{stage:?}"));
    for (edit, key) in [
        (
            ("jitter = [0.1, 15.0]", "jitter = [0.1, 400.0]"),
            "pioneer.jitter[1]",
        ),
        (
            ("at_least = 0.3", "at_least = 0.3\nat_most = 0.9"),
            "judge[0].at_least",
        ),
        (
            ("measure = \"on_target_in_view\"", "measure = \"on_targit\""),
            "on_targit",
        ),
        (
            (
                "versus = \"on_target_after_left\"",
                "against = [\"stage2\"]",
            ),
            "judge[0].against",
        ),
        (("speed = 0.1", "speed = -1.0"), "pioneer.speed"),
    ] {
        let scenarios = dir.join("scenarios");
        let _ = std::fs::remove_dir_all(&scenarios);
        std::fs::create_dir_all(&scenarios).unwrap();
        let file = scenarios.join("1B.toml");
        assert!(good.contains(edit.0), "{edit:?}");
        std::fs::write(&file, good.replace(edit.0, edit.1)).unwrap();
        let out = Process::new(marta_e2e::marta())
            .args(["validate", source.to_str().unwrap(), "--scenarios"])
            .arg(&scenarios)
            .env("RUST_LOG", "warn")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{edit:?}: {err}");
        assert!(err.contains(file.to_str().unwrap()), "{edit:?}: {err}");
        assert!(err.contains(key), "{edit:?} should name {key}: {err}");
    }
}

#[test]
fn several_seeds_run_in_parallel_and_are_summarised_together() {
    let out = temp("seeds");
    let st = curriculum(&out, &["--episodes", "2", "--seeds", "2", "--seed", "5"]);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for seed in ["seed-5", "seed-6"] {
        assert_eq!(metrics(&out.join(seed).join("reuse-stage3")).len(), 3);
    }
    assert_ne!(
        metrics(&out.join("seed-5/stage1")),
        metrics(&out.join("seed-6/stage1")),
        "seeds differ"
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains("2 seeds") && summary.contains("±"),
        "{summary}"
    );
    let scen = repo("configs/validate");
    let r = Process::new(marta_e2e::marta())
        .args([
            "report",
            out.to_str().unwrap(),
            "--step",
            "2",
            "--validation-episodes",
            "1",
        ])
        .args(["--scenarios", scen.to_str().unwrap()])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(out.join("plots/results.png").exists());
    assert!(out.join("plots/actions.png").exists());
    // The report wrote the validation table the run lacked.
    let table = std::fs::read_to_string(out.join("validation.md")).unwrap();
    assert!(table.contains("| 3B |"), "{table}");
}

#[test]
fn a_stopped_curriculum_resumes_to_the_same_result() {
    let reference = temp("cur-ref");
    let full = curriculum(&reference, &["--episodes", "3"]);
    assert!(full.status.success());
    // The same curriculum, stopped after stage 1 and one episode of reuse stage 2 (as
    // Ctrl-C would leave it): rebuild that state by training those parts on their own.
    let out = temp("cur-resume");
    let (cur, stages) = marta_app::running::curriculum::CurriculumConfig::load(
        &repo("configs/curriculum.toml"),
        &[],
    )
    .unwrap();
    let mut stages = stages;
    for s in &mut stages {
        s.training.episodes = 3;
    }
    // In-process here (the test binary is not marta); every transport gives the same bits.
    let cur = marta_app::running::curriculum::CurriculumConfig {
        out: out.clone(),
        transport: marta_app::hosting::agent::Transport::Inproc,
        ..cur
    };
    std::fs::create_dir_all(&out).unwrap();
    train::run(&stages[0], &out.join("stage1"), None).unwrap();
    let partial = train::run(
        &stages[1],
        &out.join("reuse-stage2"),
        Some(&out.join("stage1/stage1.qmem")),
    )
    .unwrap();
    assert_eq!(partial.episodes.len(), 3);
    // Cut reuse stage 2 back to one finished episode, with its checkpoint.
    let m = std::fs::read_to_string(out.join("reuse-stage2/metrics.csv")).unwrap();
    let kept: Vec<&str> = m.lines().take(2).collect();
    std::fs::write(
        out.join("reuse-stage2/metrics.csv"),
        format!("{}\n", kept.join("\n")),
    )
    .unwrap();
    let mut one = stages[1].clone();
    one.training.episodes = 1;
    let first = train::run(
        &one,
        &temp("cur-one"),
        Some(&out.join("stage1/stage1.qmem")),
    )
    .unwrap();
    std::fs::copy(&first.memory, out.join("reuse-stage2/checkpoint-1.qmem")).unwrap();
    std::fs::remove_file(out.join("reuse-stage2/stage2.qmem")).unwrap();
    let (results, _) = marta_app::running::curriculum::run(&cur, &stages, true).unwrap();
    assert_eq!(results.len(), 5);
    for dir in [
        "stage1",
        "reuse-stage2",
        "reuse-stage3",
        "scratch-stage2",
        "scratch-stage3",
    ] {
        assert_eq!(
            metrics(&out.join(dir)),
            metrics(&reference.join(dir)),
            "{dir}"
        );
    }
    assert_eq!(
        std::fs::read(out.join("reuse-stage3/stage3.qmem")).unwrap(),
        std::fs::read(reference.join("reuse-stage3/stage3.qmem")).unwrap()
    );
    // --resume of something that is not a curriculum run: exit 2, nothing written.
    let empty = temp("cur-empty");
    let bad = curriculum(&empty, &["--resume"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(!empty.exists());
}

#[test]
fn the_metrics_explain_each_episode_choices_reward_terms_and_limits() {
    let out = temp("diagnostics");
    let o = train::run(&stage(1, 8), &out, None).unwrap();
    let rows = marta_app::store::metrics::read(&out.join("metrics.csv")).unwrap();
    assert_eq!(rows.len(), o.episodes.len());
    let mut limits = 0;
    for r in &rows {
        let shares = r.explore + r.exploit + r.curious;
        assert!(
            (shares - 1.0).abs() < 1e-3,
            "episode {}: shares {shares}",
            r.episode
        );
        assert_eq!(r.curious, 0.0, "stage 1 has no curiosity");
        let terms: f32 = marta_vocab::Part::ALL.iter().map(|p| r.terms[*p]).sum();
        assert!((terms - r.reward).abs() < 1e-3, "episode {}", r.episode);
        if r.end == marta_vocab::EpisodeEnd::JointLimit {
            limits += 1;
            // In stage 1 only the motor actions move the head, each toward one side.
            let expected = match r.limit {
                Some(marta_vocab::JointLimit::YawLow) => 2,
                Some(marta_vocab::JointLimit::YawHigh) => 3,
                Some(marta_vocab::JointLimit::PitchLow) => 4,
                Some(marta_vocab::JointLimit::PitchHigh) => 5,
                None => panic!("episode {} ended on a limit without naming it", r.episode),
            };
            assert_eq!(r.last_action, Some(expected), "episode {}", r.episode);
            assert_eq!((r.emphasis.as_str(), r.goal.as_str()), ("none", ""));
        } else {
            assert_eq!((r.limit, r.last_action), (None, None));
        }
    }
    assert!(limits > 0, "no episode of 8 ended on a limit");
}

/// `marta train … --resume`, its backend as asked for by `env` (name, value; an
/// empty value removes it).
fn resume(out: &Path, env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Process::new(marta_e2e::marta());
    c.args(["train", repo("configs/stage1.toml").to_str().unwrap()])
        .args([
            "--episodes",
            "2",
            "--transport",
            "inproc",
            "--resume",
            "--out",
        ])
        .arg(out)
        .env("RUST_LOG", "warn")
        .env_remove("MARTA_BACKEND");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// A run goes on with the bits of its own renderer: made on GL, `--resume` with no
/// `MARTA_BACKEND` stays on the stored GL; an explicit other backend, or a stored one
/// this machine lacks, is refused with exit 2 naming both backends and the file, and
/// nothing is written.
#[test]
fn resume_renders_on_the_stored_backend_and_refuses_another() {
    let out = temp("backend");
    let st = Process::new(marta_e2e::marta())
        .args(["train", repo("configs/stage1.toml").to_str().unwrap()])
        .args(["--episodes", "2", "--transport", "inproc", "--out"])
        .arg(&out)
        .env("RUST_LOG", "warn")
        .env("MARTA_BACKEND", "gl")
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let stored = marta_app::store::run::stored_identity(&out)
        .unwrap()
        .unwrap();
    assert_eq!(stored.backend, marta_sim::Backend::Gl);
    let files = |d: &Path| {
        ["metrics.csv", "backend.toml", "stage1.qmem"].map(|f| std::fs::read(d.join(f)).unwrap())
    };
    let before = files(&out);
    let o = resume(&out, &[("MARTA_BACKEND", "vulkan")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("backend.toml")
            && err.contains("rendered with gl")
            && err.contains("MARTA_BACKEND asks for vulkan"),
        "{err}"
    );
    assert_eq!(files(&out), before);
    let o = resume(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(files(&out), before);
    // A run made on Vulkan, resumed where Vulkan is missing: auto would render on GL.
    let text = std::fs::read_to_string(out.join("backend.toml")).unwrap();
    std::fs::write(
        out.join("backend.toml"),
        text.replace("backend = \"gl\"", "backend = \"vulkan\""),
    )
    .unwrap();
    let o = resume(
        &out,
        &[
            ("VK_ICD_FILENAMES", "/nonexistent.json"),
            ("VK_DRIVER_FILES", "/nonexistent.json"),
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("backend.toml")
            && err.contains("rendered with vulkan")
            && err.contains("not available here")
            && err.contains("auto would render with gl"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// A curriculum file declaring a fourth stage, a copy of stage 3 under another name
/// that reuses it, and a claim about it: nothing but data.
fn four_stage_curriculum(dir: &Path) -> std::path::PathBuf {
    let stage = |k: u8| {
        repo(&format!("configs/stage{k}.toml"))
            .display()
            .to_string()
    };
    let text = format!(
        r#"transport = "inproc"
claims = [
  "reuse-stage2 > stage1: reward, steps",
  "reuse-stage3 > reuse-stage2: reward, steps",
  "reuse-stage2 > scratch-stage2: reward, steps",
  "reuse-stage3 > scratch-stage3: reward, steps",
  "reuse-again > scratch-again: reward",
]

[[stages]]
name = "stage1"
file = {s1:?}

[[stages]]
name = "stage2"
file = {s2:?}
reuses = "stage1"
arms = ["reuse", "scratch"]

[[stages]]
name = "stage3"
file = {s3:?}
reuses = "stage2"
arms = ["reuse", "scratch"]

[[stages]]
name = "again"
file = {s3:?}
reuses = "stage3"
arms = ["reuse", "scratch"]
"#,
        s1 = stage(1),
        s2 = stage(2),
        s3 = stage(3),
    );
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join("curriculum-4.toml");
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn a_fourth_stage_declared_in_the_curriculum_file_trains_in_both_arms_with_its_claim() {
    let dir = temp("cur-four");
    let file = four_stage_curriculum(&dir);
    let out = dir.join("run");
    let o = Process::new(marta_e2e::marta())
        .arg("curriculum")
        .arg(&file)
        .args(["--episodes", "2", "--out"])
        .arg(&out)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for arm in ["reuse", "scratch"] {
        // Its folder, and its metrics: a header and two episodes.
        assert_eq!(metrics(&out.join(format!("{arm}-again"))).len(), 3, "{arm}");
    }
    // The reuse arm's fourth stage started from the third stage's memory, which it grew.
    let cfg = std::fs::read_to_string(out.join("reuse-again/config.toml")).unwrap();
    assert!(cfg.contains("stage = 3"), "{cfg}");
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| reuse | again | 2 |"), "{summary}");
    assert!(summary.contains("| scratch | again | 2 |"), "{summary}");
    let claims = std::fs::read_to_string(out.join("claims.md")).unwrap();
    assert!(
        claims.contains("| 9 | reuse-again > scratch-again | Reward |"),
        "{claims}"
    );
    assert!(!claims.contains("| 10 |"), "{claims}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_curriculum_whose_claim_names_no_stage_folder_is_refused_naming_it() {
    let dir = temp("cur-bad-claim");
    let file = four_stage_curriculum(&dir);
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("reuse-again > scratch-again", "reuse-agian > scratch-again");
    std::fs::write(&file, text).unwrap();
    let o = Process::new(marta_e2e::marta())
        .args(["config", "check"])
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("claims[4]") && err.contains("reuse-agian"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
