//! Hostile inputs and shared folders: a run folder has one owner, a finished run is
//! never overwritten without `--force`, a malformed message is refused by every
//! consumer, and a file's counts cannot make a loader allocate without bound.

#![allow(clippy::unwrap_used)]

use marta_e2e::{repo, wait_for};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

/// Counts the bytes of the largest single allocation made by a thread that asks for
/// it, to show what a loader requests.
struct Largest;
thread_local! {
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static LARGEST: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// What `f` returns, and the largest single allocation it made on this thread.
pub fn largest_allocation<T>(f: impl FnOnce() -> T) -> (T, usize) {
    LARGEST.with(|l| l.set(0));
    COUNTING.with(|c| c.set(true));
    let out = f();
    COUNTING.with(|c| c.set(false));
    (out, LARGEST.with(std::cell::Cell::get))
}

// SAFETY: forwards to the system allocator and only records the request size.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.try_with(std::cell::Cell::get).unwrap_or(false) {
            let _ = LARGEST.try_with(|l| l.set(l.get().max(layout.size())));
        }
        // SAFETY: the caller's layout is passed on unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the pointer came from `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOC: Largest = Largest;

fn temp(name: &str) -> PathBuf {
    marta_e2e::temp("hostile", name)
}

fn train(out: &Path, seed: u32, episodes: u32, extra: &[&str]) -> Command {
    let mut c = Command::new(marta_e2e::marta());
    c.args(["train", repo("configs/stage1.toml").to_str().unwrap()])
        .args([
            "--episodes",
            &episodes.to_string(),
            "--seed",
            &seed.to_string(),
        ])
        .args(["--out", out.to_str().unwrap(), "--record", "none"])
        .args(extra)
        .env("RUST_LOG", "warn");
    c
}

fn run(mut c: Command) -> Output {
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn files(dir: &Path) -> (String, Vec<u8>) {
    (
        std::fs::read_to_string(dir.join("metrics.csv")).unwrap(),
        std::fs::read(dir.join("stage1.qmem")).unwrap(),
    )
}

#[test]
fn a_second_run_into_a_folder_in_use_is_exit_2_and_the_first_finishes_unharmed() {
    let out = temp("shared");
    let first = train(&out, 1, 20, &["--transport", "processes"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = first.id();
    wait_for("the first run's config", Duration::from_secs(60), || {
        out.join("config.toml").exists()
    });
    let second = run(train(&out, 2, 20, &["--transport", "inproc"]));
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    assert!(
        stderr(&second).contains(&format!("is in use by pid {pid}")),
        "{}",
        stderr(&second)
    );
    let done = marta_e2e::finish(first, marta_e2e::CHILD_LIMIT);
    assert!(done.status.success(), "{}", stderr(&done));
    let reference = temp("shared-ref");
    assert!(
        run(train(&reference, 1, 20, &["--transport", "inproc"]))
            .status
            .success()
    );
    assert_eq!(files(&out), files(&reference));
}

#[test]
fn a_finished_run_is_never_overwritten_unless_forced_and_then_kept() {
    let out = temp("finished");
    assert!(
        run(train(&out, 1, 2, &["--transport", "inproc"]))
            .status
            .success()
    );
    let before = files(&out);
    let again = run(train(&out, 2, 2, &["--transport", "inproc"]));
    assert_eq!(again.status.code(), Some(2), "{}", stderr(&again));
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));
    assert_eq!(files(&out), before, "the refused run touched the folder");
    let forced = run(train(&out, 2, 2, &["--transport", "inproc", "--force"]));
    assert!(forced.status.success(), "{}", stderr(&forced));
    let name = out.file_name().unwrap().to_string_lossy().into_owned();
    let old: Vec<PathBuf> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(&format!("{name}.old-")))
        })
        .collect();
    assert_eq!(old.len(), 1, "{old:?}");
    assert_eq!(files(&old[0]), before, "the old run was not kept whole");
    assert_ne!(files(&out), before, "--force did not run anew");
    // A validation table is not overwritten either.
    let validate = |force: bool| {
        let mut c = Command::new(marta_e2e::marta());
        c.args([
            "validate",
            out.to_str().unwrap(),
            "--experiment",
            "1A",
            "--episodes",
            "2",
        ])
        .args(["--scenarios", repo("configs/validate").to_str().unwrap()])
        .env("RUST_LOG", "warn");
        if force {
            c.arg("--force");
        }
        run(c)
    };
    assert!(validate(false).status.success());
    let twice = validate(false);
    assert_eq!(twice.status.code(), Some(2), "{}", stderr(&twice));
    assert!(validate(true).status.success());
    // A curriculum into a finished stage run is refused the same way.
    let mut c = Command::new(marta_e2e::marta());
    c.args([
        "curriculum",
        "--episodes",
        "1",
        "--out",
        out.to_str().unwrap(),
    ])
    .env("RUST_LOG", "warn");
    let cur = run(c);
    assert_eq!(cur.status.code(), Some(2), "{}", stderr(&cur));
    for p in old {
        let _ = std::fs::remove_dir_all(p);
    }
}

#[test]
fn a_malformed_message_is_refused_by_every_consumer() {
    use marta_runtime::Message;
    use marta_runtime::StepSink;
    use marta_runtime::messages::{Frame, Salience, StepLog, salience_flags};
    let mut frame = Frame::boxed();
    frame.stamp(1, 0);
    (frame.width, frame.height) = (64, 64);
    let mut sal = Salience::boxed();
    sal.stamp(1, 0);
    let mut log = StepLog::boxed();
    log.stamp(1, 0);
    // The ground truth of validation, and the recorder.
    let cfg = marta_app::store::config::StageConfig::load(&repo("configs/stage1.toml")).unwrap();
    let dir = temp("malformed");
    std::fs::create_dir_all(&dir).unwrap();
    let mut sink =
        marta_app::hosting::record::RunRecorder::new(&cfg, &dir, None, "inproc").unwrap();
    assert!(marta_app::running::truth::ground_truth(&frame, &sal).is_ok());
    (frame.width, frame.height) = (1024, 1024);
    let e = marta_app::running::truth::ground_truth(&frame, &sal).unwrap_err();
    assert!(e.to_string().contains("1024×1024"), "{e}");
    let e = sink.step(&log, &frame, &sal).unwrap_err();
    assert!(with_causes(&*e).contains("1024×1024"), "{e}");
    (frame.width, frame.height) = (64, 64);
    sal.flags = salience_flags::WINNER;
    sal.winner_cell = 999;
    let e = marta_app::running::truth::ground_truth(&frame, &sal).unwrap_err();
    assert!(e.to_string().contains("winner_cell"), "{e}");
    let e = sink.step(&log, &frame, &sal).unwrap_err();
    assert!(with_causes(&*e).contains("winner_cell"), "{e}");
    sink.finish().unwrap();
    // Cognition refuses a winner off the grid.
    let memory = marta_cognition::memory::ProceduralMemory::new(cfg.stage, cfg.stage.actions());
    let cognition = marta_cognition::Cognition::new(
        &cfg.cognition,
        cfg.stage,
        memory,
        marta_cognition::Mode::Train,
    )
    .unwrap();
    let mut codelet = marta_cognition::codelet::CognitionCodelet::new(cognition, 1, 1);
    let mut body = marta_runtime::messages::Body::boxed();
    body.stamp(1, 0);
    let (mut cmd, mut control, mut out) = (
        marta_runtime::Command::boxed(),
        marta_runtime::AttentionControl::boxed(),
        StepLog::boxed(),
    );
    let e = marta_runtime::Codelet::process(
        &mut codelet,
        (&sal, &body),
        (&mut cmd, &mut control, &mut out),
    )
    .unwrap_err();
    assert!(e.to_string().contains("winner_cell"), "{e}");
}

#[test]
fn a_memory_file_claiming_four_billion_rows_is_refused_without_allocating_them() {
    let m = marta_cognition::memory::ProceduralMemory::new(marta_vocab::Stage::Three, 17);
    let mut bytes = m.to_bytes();
    // The row count sits after the magic, the version, the stage and the actions.
    bytes[17..21].copy_from_slice(&u32::MAX.to_le_bytes());
    let (r, largest) = largest_allocation(|| {
        marta_cognition::memory::ProceduralMemory::from_bytes(&bytes, Path::new("huge.qmem"))
    });
    let e = r.unwrap_err().to_string();
    assert!(e.contains("huge.qmem"), "{e}");
    // The claim is about 290 GB; the loader checks the length first and asks for
    // nothing of that size (its empty memory's index is 64 K entries).
    assert!(largest < 1 << 20, "the loader allocated {largest} bytes");
}

/// An error's message followed by each of its causes.
fn with_causes(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text = format!("{text}: {c}");
        cause = c.source();
    }
    text
}
