//! The actors over iceoryx2, as real actor processes (`marta run -`): the three transports
//! agree, a `kill -9` is survived bit for bit, leftovers of a killed run do not stop the
//! next one, and parallel runs do not interfere.

#![allow(clippy::unwrap_used)]

use marta_e2e::{actor_pid, repo, rows, wait_for};

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

fn temp(name: &str) -> PathBuf {
    marta_e2e::temp("actors", name)
}

fn train(out: &Path, transport: &str, episodes: u32) -> Child {
    train_with(out, transport, episodes, &[])
}

/// [`train`] with more arguments.
fn train_with(out: &Path, transport: &str, episodes: u32, extra: &[&str]) -> Child {
    train_stage(1, out, transport, episodes, extra)
}

/// [`train_with`] of `configs/stage<stage>.toml`.
fn train_stage(stage: u8, out: &Path, transport: &str, episodes: u32, extra: &[&str]) -> Child {
    let config = repo(&format!("configs/stage{stage}.toml"));
    marta_e2e::spawn_run(
        Command::new(marta_e2e::marta())
            .args([
                "train",
                config.to_str().unwrap(),
                "--episodes",
                &episodes.to_string(),
            ])
            .args(["--transport", transport, "--out", out.to_str().unwrap()])
            .args(extra),
    )
}

fn files(dir: &Path) -> (String, Vec<u8>) {
    let memory = ["stage1.qmem", "stage4.qmem"]
        .into_iter()
        .map(|m| dir.join(m))
        .find(|m| m.exists())
        .unwrap();
    (
        std::fs::read_to_string(dir.join("metrics.csv")).unwrap(),
        std::fs::read(memory).unwrap(),
    )
}

#[test]
fn all_three_transports_and_a_repeated_run_give_the_same_metrics_and_memory() {
    let dirs: Vec<PathBuf> = ["inproc", "threads", "processes", "processes"]
        .iter()
        .enumerate()
        .map(|(i, t)| temp(&format!("t{i}-{t}")))
        .collect();
    for (dir, t) in dirs
        .iter()
        .zip(["inproc", "threads", "processes", "processes"])
    {
        marta_e2e::finish_ok(train(dir, t, 4));
    }
    let reference = files(&dirs[0]);
    assert_eq!(reference.0.lines().count(), 5);
    for d in &dirs[1..] {
        assert_eq!(files(d), reference, "{}", d.display());
    }
}

fn crash_run(kind: &str) {
    crash_run_in(1, kind);
}

fn crash_run_in(stage: u8, kind: &str) {
    let episodes = 10;
    let clean = temp(&format!("crash-ref-{kind}-{stage}"));
    marta_e2e::finish_ok(train_stage(stage, &clean, "inproc", episodes, &[]));
    let out = temp(&format!("crash-{kind}-{stage}"));
    let child = train_stage(stage, &out, "processes", episodes, &[]);
    let launcher = child.id();
    // Let two episodes finish, then kill the actor in the middle of the third.
    wait_for("two episodes", Duration::from_secs(120), || rows(&out) >= 2);
    // At once: the third episode has just begun.
    let pid = actor_pid(launcher, kind).expect("the actor runs");
    let st = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let killed_during = rows(&out);
    let log = marta_e2e::finish_ok(child);
    assert!(
        killed_during < episodes as usize,
        "the kill came after the run"
    );
    assert!(
        log.contains("restarting from the last checkpoint"),
        "no restart: {log}"
    );
    assert_eq!(
        files(&out),
        files(&clean),
        "the resumed run differs from the uninterrupted one"
    );
}

#[test]
fn kill_9_of_the_cognition_actor_is_survived_bit_for_bit() {
    crash_run("cognition");
}

#[test]
fn kill_9_of_the_sim_actor_is_survived_bit_for_bit() {
    crash_run("sim");
}

#[test]
fn kill_9_of_the_cognition_actor_in_stage_4_is_survived_bit_for_bit() {
    crash_run_in(4, "cognition");
}

/// An actor that ends as the actors start (here a `kill -9` as soon as the sim's
/// process exists, long before its renderer is up and it says hello) costs a start,
/// not the run.
#[test]
fn an_actor_killed_before_it_said_hello_is_started_again() {
    let out = temp("died-starting");
    let child = train(&out, "processes", 2);
    let launcher = child.id();
    wait_for("the sim actor's process", Duration::from_secs(60), || {
        actor_pid(launcher, "sim").is_some_and(|pid| {
            Command::new("kill")
                .args(["-9", &pid.to_string()])
                .status()
                .unwrap()
                .success()
        })
    });
    let log = marta_e2e::finish_ok(child);
    assert!(log.contains("starting the actors again"), "{log}");
    assert_eq!(rows(&out), 2);
}

/// `child` once it has finished an episode into `out`, with its four actors' pids.
fn running(child: Child, out: &Path) -> (Child, Vec<u32>) {
    wait_for("an episode", Duration::from_secs(120), || rows(out) >= 1);
    let pids: Vec<u32> = ["sim", "attention", "cognition", "recorder"]
        .iter()
        .filter_map(|k| actor_pid(child.id(), k))
        .collect();
    assert_eq!(pids.len(), 4);
    (child, pids)
}

#[test]
fn a_run_that_records_nothing_runs_no_recorder_actor() {
    let out = temp("no-recorder");
    let child = train_with(&out, "processes", 8, &["--record", "none"]);
    wait_for("an episode", Duration::from_secs(120), || rows(&out) >= 1);
    let launcher = child.id();
    for actor in ["sim", "attention", "cognition"] {
        assert!(actor_pid(launcher, actor).is_some(), "{actor} does not run");
    }
    assert_eq!(
        actor_pid(launcher, "recorder"),
        None,
        "an idle recorder runs"
    );
    marta_e2e::finish_ok(child);
    assert_eq!(rows(&out), 8);
}

#[test]
fn a_run_after_a_killed_run_starts_cleanly() {
    let out = temp("killed");
    let (mut child, pids) = running(train(&out, "processes", 50), &out);
    let launcher = child.id();
    // Kill everything, launcher first, so nothing cleans up after itself.
    for pid in std::iter::once(launcher).chain(pids) {
        let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
    }
    let _ = child.wait();
    let next = temp("after-killed");
    marta_e2e::finish_ok(train(&next, "processes", 2));
    assert_eq!(rows(&next), 2);
}

#[test]
fn the_actors_stop_when_their_launcher_is_killed() {
    let out = temp("orphans");
    let (mut child, pids) = running(train(&out, "processes", 50), &out);
    let launcher = child.id();
    let _ = Command::new("kill")
        .args(["-9", &launcher.to_string()])
        .status();
    let _ = child.wait();
    // Each gets SIGTERM from the kernel when its parent dies.
    // A zombie has stopped; whether it is reaped is up to the machine's init.
    let alive = |pid: &u32| {
        std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
            s.rsplit(')')
                .next()
                .is_some_and(|r| !r.trim_start().starts_with('Z'))
        })
    };
    wait_for(
        "the orphaned actors to stop",
        Duration::from_secs(30),
        || !pids.iter().any(alive),
    );
}

#[test]
fn two_runs_in_parallel_do_not_interfere() {
    let (a, b, reference) = (temp("par-a"), temp("par-b"), temp("par-ref"));
    let (ca, cb) = (train(&a, "processes", 3), train(&b, "processes", 3));
    marta_e2e::finish_ok(ca);
    marta_e2e::finish_ok(cb);
    marta_e2e::finish_ok(train(&reference, "inproc", 3));
    assert_eq!(files(&a), files(&reference));
    assert_eq!(files(&b), files(&reference));
}

#[test]
fn ctrl_c_stops_every_actor_and_leaves_a_valid_run() {
    let out = temp("ctrlc");
    // Many short episodes: the stop lands mid-run, and the test stays short on a
    // loaded machine, where every lockstep hop waits for a core.
    let (episodes, short) = (40, ["--set", "cognition.max_steps=50"]);
    let (child, actors) = running(train_with(&out, "processes", episodes, &short), &out);
    let out_put = marta_e2e::interrupt(child);
    assert!(String::from_utf8_lossy(&out_put.stderr).contains("interrupted during episode"));
    // Every actor is gone, the metrics parse and the checkpoint loads.
    for pid in actors {
        assert!(
            !Path::new(&format!("/proc/{pid}")).exists()
                || std::fs::read_to_string(format!("/proc/{pid}/stat"))
                    .map(|s| s.contains(") Z "))
                    .unwrap_or(true),
            "actor {pid} still runs"
        );
    }
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let n = metrics.lines().count() - 1;
    assert!((1..episodes as usize).contains(&n));
    // Every line is a whole row.
    let rows = marta_app::store::metrics::read(&out.join("metrics.csv")).unwrap();
    assert_eq!(rows.len(), n);
    let m =
        marta_cognition::memory::ProceduralMemory::load(&out.join(format!("checkpoint-{n}.qmem")))
            .unwrap();
    assert!(!m.is_empty());
    // --resume finishes it, and the result is the uninterrupted run's.
    let resumed = Command::new(marta_e2e::marta())
        .args([
            "train",
            repo("configs/stage1.toml").to_str().unwrap(),
            "--episodes",
            &episodes.to_string(),
        ])
        .args(["--out", out.to_str().unwrap(), "--resume"])
        .args(short)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    marta_e2e::finish_ok(resumed);
    let reference = temp("ctrlc-ref");
    marta_e2e::finish_ok(train_with(&reference, "inproc", episodes, &short));
    assert_eq!(files(&out), files(&reference));
}

/// A Ctrl-C while the actors start (as soon as the sim's process exists) is a stop
/// like any other: exit 130 before episode 1, and `--resume` runs the whole run.
/// Before, the wait for the actors' hellos hid the stop behind a see-through error:
/// exit 1, `error: interrupted`.
#[test]
fn ctrl_c_while_the_actors_start_is_exit_130_and_resumes() {
    let out = temp("ctrlc-starting");
    let child = train(&out, "processes", 2);
    let launcher = child.id();
    wait_for("the sim actor's process", Duration::from_secs(60), || {
        actor_pid(launcher, "sim").is_some()
    });
    let stopped = marta_e2e::interrupt(child);
    let log = String::from_utf8_lossy(&stopped.stderr);
    assert!(log.contains("interrupted before episode 1"), "{log}");
    marta_e2e::finish_ok(train_with(&out, "processes", 2, &["--resume"]));
    assert_eq!(rows(&out), 2);
}

#[test]
fn resume_of_something_that_is_not_a_run_is_exit_2() {
    let empty = temp("not-a-run");
    std::fs::create_dir_all(&empty).unwrap();
    let o = Command::new(marta_e2e::marta())
        .args([
            "train",
            repo("configs/stage1.toml").to_str().unwrap(),
            "--out",
            empty.to_str().unwrap(),
            "--resume",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a run to resume"));
    // A run of another configuration is not resumed with this one, and nothing is overwritten.
    let run = temp("other-config");
    marta_e2e::finish_ok(train(&run, "inproc", 2));
    let before = files(&run);
    let o = Command::new(marta_e2e::marta())
        .args([
            "train",
            repo("configs/stage1.toml").to_str().unwrap(),
            "--episodes",
            "3",
            "--out",
            run.to_str().unwrap(),
            "--resume",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(files(&run), before);
}

#[test]
fn a_from_file_of_another_format_version_is_exit_2() {
    let run = temp("version");
    marta_e2e::finish_ok(train(&run, "inproc", 1));
    let mut bytes = std::fs::read(run.join("stage1.qmem")).unwrap();
    bytes[8] = 9;
    let bad = run.join("v9.qmem");
    std::fs::write(&bad, bytes).unwrap();
    let o = Command::new(marta_e2e::marta())
        .args([
            "train",
            repo("configs/stage2.toml").to_str().unwrap(),
            "--from",
            bad.to_str().unwrap(),
            "--out",
            temp("version-out").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("v9.qmem") && err.contains("version 9"),
        "{err}"
    );
}

#[test]
fn free_running_reports_tick_rates_and_message_counts() {
    let out = temp("free");
    for transport in ["processes", "threads"] {
        let o = Command::new(marta_e2e::marta())
            .args([
                "free",
                repo("configs/stage1.toml").to_str().unwrap(),
                "--seconds",
                "2",
                "--speed",
                "20",
            ])
            .args(["--transport", transport, "--out", out.to_str().unwrap()])
            .env("RUST_LOG", "warn")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // 200 ms / 20 = a 10 ms period: about 100 ticks a second for every actor.
        for actor in ["sim", "attention", "cognition", "recorder"] {
            let line = text
                .lines()
                .find(|l| l.starts_with(actor))
                .unwrap_or_else(|| panic!("{actor} missing: {text}"));
            let cols: Vec<&str> = line.split_whitespace().collect();
            let rate: f64 = cols[1].parse().unwrap();
            let processed: u64 = cols[2].parse().unwrap();
            assert!(
                (40.0..=110.0).contains(&rate),
                "{transport} {actor}: {rate} ticks/s"
            );
            assert!(processed > 20, "{transport} {actor}: processed {processed}");
        }
    }
}
