//! Helpers shared by the end-to-end tests: repository paths, temporary folders, the
//! `marta` binary and file hashes.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A path in the repository.
pub fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

/// Where the tests' temporary folders go: `marta-tests` in the temporary directory,
/// which `make test` removes after a passing run (a failing run's stay to be read).
pub fn temp_root() -> PathBuf {
    let root = std::env::temp_dir().join("marta-tests");
    std::fs::create_dir_all(&root).expect("the temporary directory is writable");
    root
}

/// The temporary folder of `suite`'s test `name`, in [`temp_root`], as it is.
pub fn temp_path(suite: &str, name: &str) -> PathBuf {
    temp_root().join(format!("{suite}-{name}-{}", std::process::id()))
}

/// A fresh (removed) temporary folder for `suite`'s test `name`, in [`temp_root`].
pub fn temp(suite: &str, name: &str) -> PathBuf {
    let d = temp_path(suite, name);
    // Absent is the usual case.
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The `marta` binary of this build profile, built first if needed (this package
/// only tests it, so cargo does not build it for us).
pub fn marta() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().expect("the test executable has a path");
        // target/<profile>/deps/<test>
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("tests run from target/<profile>/deps");
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut build = std::process::Command::new(cargo);
        build.args(["build", "-q", "-p", "marta-cli", "--bin", "marta"]);
        if release {
            build.arg("--release");
        }
        let st = build.current_dir(repo("")).status().expect("cargo runs");
        assert!(st.success(), "building the marta binary failed");
        profile_dir.join("marta")
    })
}

/// The SHA-256 of bytes, in hex.
fn hex_sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The SHA-256 of a file, in hex.
pub fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    hex_sha256(&bytes)
}

/// The SHA-256 of a CSV file cut to its first `n` columns (every line ends in `\n`).
pub fn sha256_of_columns(path: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let cut: String = text
        .lines()
        .map(|l| l.split(',').take(n).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    hex_sha256(cut.as_bytes())
}

/// Episodes in a run folder's `metrics.csv` (0 before it exists).
pub fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .map(|s| s.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

/// The pid of the actor process `kind` (`marta run - --label actor-<kind>`) whose
/// parent is `parent`.
pub fn actor_pid(parent: u32, kind: &str) -> Option<u32> {
    let out = std::process::Command::new("pgrep")
        .args([
            "-P",
            &parent.to_string(),
            "-f",
            &format!("label actor-{kind}( |$)"),
        ])
        .output()
        .ok()?;
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .next()?
        .trim()
        .parse()
        .ok()
}

/// Waits until `f` holds, failing after `timeout`.
pub fn wait_for(what: &str, timeout: std::time::Duration, mut f: impl FnMut() -> bool) {
    let t = std::time::Instant::now();
    while !f() {
        assert!(t.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// How long a `marta` child of a test may run before [`finish`] stops it: far more
/// than any test's run takes, so that a hang fails with its log instead of stalling
/// the suite.
pub const CHILD_LIMIT: std::time::Duration = std::time::Duration::from_secs(300);

/// Sends Ctrl-C (SIGINT) to `child`, waits for it as [`finish`] does, and checks that
/// it stopped on an episode (exit 130); returns what it printed.
pub fn interrupt(child: std::process::Child) -> std::process::Output {
    let sent = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(sent.success(), "SIGINT could not be sent");
    let out = finish(child, CHILD_LIMIT);
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Starts `cmd` as a run of `marta`: warnings only, standard output discarded,
/// standard error kept for [`finish_ok`].
pub fn spawn_run(cmd: &mut std::process::Command) -> std::process::Child {
    cmd.env("RUST_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("marta starts")
}

/// Waits for a run started by [`spawn_run`] and checks it succeeded; returns its log.
pub fn finish_ok(child: std::process::Child) -> String {
    let out = finish(child, CHILD_LIMIT);
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{log}");
    log
}

/// Waits for `child` like `wait_with_output`, but kills it and fails, with what it
/// printed, when it runs past `limit`.
pub fn finish(mut child: std::process::Child, limit: std::time::Duration) -> std::process::Output {
    use std::io::Read;
    fn drain(r: Option<impl Read + Send + 'static>) -> std::thread::JoinHandle<Vec<u8>> {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                // A read error keeps what came before it.
                let _ = r.read_to_end(&mut buf);
            }
            buf
        })
    }
    let (out, err) = (drain(child.stdout.take()), drain(child.stderr.take()));
    let t = std::time::Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("the child can be waited on") {
            break st;
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            let err = String::from_utf8_lossy(&err.join().unwrap_or_default()).into_owned();
            panic!("marta ran past {limit:?} and was killed; it printed:\n{err}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    std::process::Output {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}
