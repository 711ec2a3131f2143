//! The soak test (`make soak`, not part of `make test`): for SOAK_SECONDS, back-to-back
//! runs with random kill -9s of any actor, random Ctrl-Cs followed by `--resume`, and
//! two runs in parallel, while one long run trains beside them. Afterwards every
//! finished run must equal its uninterrupted twin byte for byte, no iceoryx2 files may
//! be left behind, and the long run's resident memory is reported at its start and end.

#![allow(clippy::unwrap_used)]

use marta_e2e::{actor_pid, repo, rows};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn train(out: &Path, transport: &str, episodes: u32, seed: u32, resume: bool) -> Command {
    let mut c = Command::new(marta_e2e::marta());
    c.args(["train", repo("configs/stage1.toml").to_str().unwrap()])
        .args([
            "--episodes",
            &episodes.to_string(),
            "--seed",
            &seed.to_string(),
        ])
        .args(["--transport", transport, "--out", out.to_str().unwrap()])
        .args(["--record", "none"])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if resume {
        c.arg("--resume");
    }
    c
}

fn curriculum(out: &Path, resume: bool) -> Command {
    let mut c = Command::new(marta_e2e::marta());
    c.args([
        "curriculum",
        repo("configs/curriculum.toml").to_str().unwrap(),
    ])
    .args([
        "--episodes",
        "2",
        "--transport",
        "processes",
        "--record",
        "none",
    ])
    .args(["--out", out.to_str().unwrap()])
    .env("RUST_LOG", "warn")
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    if resume {
        c.arg("--resume");
    }
    c
}

/// A stage folder's metrics and final memory (whichever stage it is).
fn files(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    let memory = (1..=3)
        .map(|k| dir.join(format!("stage{k}.qmem")))
        .find(|p| p.exists())
        .map(|p| std::fs::read(p).unwrap())
        .unwrap_or_default();
    (
        std::fs::read(dir.join("metrics.csv")).unwrap_or_default(),
        memory,
    )
}

/// Entries of the shared-memory and iceoryx2 service folders, but iceoryx2's one
/// global management segment, which every process on the machine shares and keeps.
fn ipc_files() -> usize {
    ["/dev/shm", "/tmp/iceoryx2"]
        .iter()
        .map(|d| walk_count(Path::new(d)))
        .sum()
}

fn walk_count(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |es| {
        es.flatten()
            .map(|e| {
                if e.path().is_dir() {
                    walk_count(&e.path())
                } else {
                    usize::from(!e.file_name().to_string_lossy().ends_with(".global_mgmt"))
                }
            })
            .sum()
    })
}

/// Resident memory of a process and its children, KiB.
fn rss(pid: u32) -> u64 {
    let children: u64 = ["sim", "attention", "cognition", "recorder"]
        .iter()
        .filter_map(|k| actor_pid(pid, k))
        .map(rss_one)
        .sum();
    rss_one(pid) + children
}

fn rss_one(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// A small deterministic generator, seeded from the clock and printed.
struct Rng(u64);
impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0 % n
    }
}

#[derive(Default)]
struct Tally {
    tried: u32,
    identical: u32,
    restarts: u32,
}

fn wait_ok(child: Child, what: &str) -> String {
    let out = marta_e2e::finish(child, marta_e2e::CHILD_LIMIT);
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{what}: {log}");
    log
}

#[test]
#[ignore = "runs for SOAK_SECONDS; `make soak`"]
fn soak() {
    let seconds: u64 = std::env::var("SOAK_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1800);
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
        | 1;
    println!("soak: {seconds} s, seed {seed}");
    let mut rng = Rng(seed);
    let root = marta_e2e::temp("soak", "root");
    std::fs::create_dir_all(&root).unwrap();
    let ipc_before = ipc_files();
    // The long run beside everything else.
    let long_dir = root.join("long");
    let mut long = train(&long_dir, "processes", 1_000_000, 9, false)
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(30));
    let rss_start = rss(long.id());
    let rows_start = rows(&long_dir);
    let start = Instant::now();
    let mut twins: HashMap<(u32, u32), (Vec<u8>, Vec<u8>)> = HashMap::new();
    let mut twin = |episodes: u32, seed: u32| -> (Vec<u8>, Vec<u8>) {
        twins
            .entry((episodes, seed))
            .or_insert_with(|| {
                let d = root.join(format!("twin-{episodes}-{seed}"));
                let _ = std::fs::remove_dir_all(&d);
                wait_ok(
                    train(&d, "inproc", episodes, seed, false).spawn().unwrap(),
                    "twin",
                );
                files(&d)
            })
            .clone()
    };
    let mut tallies: HashMap<&'static str, Tally> = HashMap::new();
    let mut k = 0u32;
    while start.elapsed() < Duration::from_secs(seconds) {
        k += 1;
        let episodes = 4 + rng.below(8) as u32;
        let seed = 1 + rng.below(3) as u32;
        let dir = root.join(format!("run-{k}"));
        let kinds = [
            "kill -9",
            "Ctrl-C and resume",
            "two in parallel",
            "curriculum Ctrl-C and resume",
            "validation",
        ];
        let kind = kinds[rng.below(kinds.len() as u64) as usize];
        let t = tallies.entry(kind).or_default();
        t.tried += 1;
        let ok = match kind {
            "kill -9" => {
                let child = train(&dir, "processes", episodes, seed, false)
                    .spawn()
                    .unwrap();
                // It records nothing, so it runs no recorder (recording.rs kills that one).
                let victim = ["sim", "attention", "cognition"][rng.below(3) as usize];
                let at = rng.below(episodes as u64 - 1) as usize + 1;
                let t0 = Instant::now();
                while rows(&dir) < at && t0.elapsed() < Duration::from_secs(120) {
                    std::thread::sleep(Duration::from_millis(5));
                }
                if let Some(pid) = actor_pid(child.id(), victim) {
                    let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
                }
                let log = wait_ok(child, "killed run");
                t.restarts += u32::from(log.contains("restarting from the last checkpoint"));
                files(&dir) == twin(episodes, seed)
            }
            "Ctrl-C and resume" => {
                // Its own process group, so that Ctrl-C reaches the run and its actors,
                // as a terminal's does.
                let transport = ["processes", "inproc"][rng.below(2) as usize];
                let mut c = train(&dir, transport, episodes, seed, false);
                std::os::unix::process::CommandExt::process_group(&mut c, 0);
                let child = c.spawn().unwrap();
                std::thread::sleep(Duration::from_millis(200 + rng.below(1500)));
                let group = format!("-{}", child.id());
                let _ = Command::new("kill").args(["-INT", "--", &group]).status();
                let out = marta_e2e::finish(child, marta_e2e::CHILD_LIMIT);
                let code = out.status.code();
                // 130: stopped on an episode; no code: stopped before its handler was up.
                assert!(
                    matches!(code, Some(0) | Some(130) | None),
                    "Ctrl-C: {code:?} {}",
                    String::from_utf8_lossy(&out.stderr)
                );
                if code != Some(0) {
                    let resume = dir.join("config.toml").exists();
                    wait_ok(
                        train(&dir, transport, episodes, seed, resume)
                            .spawn()
                            .unwrap(),
                        "resume",
                    );
                }
                files(&dir) == twin(episodes, seed)
            }
            "curriculum Ctrl-C and resume" => {
                let mut c = curriculum(&dir, false);
                std::os::unix::process::CommandExt::process_group(&mut c, 0);
                let child = c.spawn().unwrap();
                std::thread::sleep(Duration::from_millis(300 + rng.below(4000)));
                let group = format!("-{}", child.id());
                let _ = Command::new("kill").args(["-INT", "--", &group]).status();
                let code = marta_e2e::finish(child, marta_e2e::CHILD_LIMIT)
                    .status
                    .code();
                if code != Some(0) {
                    let resume = dir.join("stage1").join("config.toml").exists();
                    wait_ok(
                        curriculum(&dir, resume).spawn().unwrap(),
                        "curriculum resume",
                    );
                }
                let twin_dir = root.join("twin-curriculum");
                if !twin_dir.join("summary.md").exists() {
                    let _ = std::fs::remove_dir_all(&twin_dir);
                    wait_ok(
                        curriculum(&twin_dir, false).spawn().unwrap(),
                        "curriculum twin",
                    );
                }
                marta_app::running::curriculum::CurriculumConfig::default()
                    .folders()
                    .iter()
                    .all(|f| files(&dir.join(&f.dir)) == files(&twin_dir.join(&f.dir)))
            }
            "validation" => {
                let run = root.join(format!("twin-{episodes}-{seed}"));
                twin(episodes, seed);
                let validate = || {
                    let mut c = Command::new(marta_e2e::marta());
                    c.args([
                        "validate",
                        run.to_str().unwrap(),
                        "--experiment",
                        "1A",
                        "--episodes",
                        "3",
                        "--force",
                    ])
                    .args(["--scenarios", repo("configs/validate").to_str().unwrap()])
                    .env("RUST_LOG", "warn")
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped());
                    wait_ok(c.spawn().unwrap(), "validate");
                    std::fs::read(run.join("validation.csv")).unwrap()
                };
                validate() == validate()
            }
            _ => {
                let (a, b) = (dir.join("a"), dir.join("b"));
                let ca = train(&a, "processes", episodes, seed, false)
                    .spawn()
                    .unwrap();
                let cb = train(&b, "processes", episodes, seed % 3 + 1, false)
                    .spawn()
                    .unwrap();
                wait_ok(ca, "parallel a");
                wait_ok(cb, "parallel b");
                files(&a) == twin(episodes, seed) && files(&b) == twin(episodes, seed % 3 + 1)
            }
        };
        let t = tallies.get_mut(kind).unwrap();
        t.identical += u32::from(ok);
        assert!(
            ok,
            "run {k} ({kind}, {episodes} episodes, seed {seed}) differs from its twin"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    let rss_end = rss(long.id());
    let rows_end = rows(&long_dir);
    let _ = Command::new("kill")
        .args(["-INT", &long.id().to_string()])
        .status();
    let st = long.wait().unwrap();
    assert_eq!(st.code(), Some(130));
    std::thread::sleep(Duration::from_secs(3));
    let ipc_left = ipc_files();
    // What a kill -9 leaves is removed by the next run's start: one more short run.
    let last = root.join("last");
    wait_ok(
        train(&last, "processes", 1, 1, false).spawn().unwrap(),
        "the last run",
    );
    let ipc_after = ipc_files();
    let mut report = format!(
        "soak of {:.0} s (seed {seed}), {k} runs\n\n| fault | tried | identical to its twin | restarts seen |\n|---|---|---|---|\n",
        start.elapsed().as_secs_f64()
    );
    let mut names: Vec<_> = tallies.keys().copied().collect();
    names.sort();
    for n in names {
        let t = &tallies[n];
        report += &format!("| {n} | {} | {} | {} |\n", t.tried, t.identical, t.restarts);
    }
    report += &format!(
        "\nlong run (processes, beside the others): {} → {} episodes; resident memory {rss_start} KiB at the start, {rss_end} KiB at the end\n\
         iceoryx2 files in /dev/shm and /tmp/iceoryx2: {ipc_before} before, {ipc_left} when the soak ended, {ipc_after} after one more run (which removes what dead nodes left)\n",
        rows_start, rows_end
    );
    println!("{report}");
    let out = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/soak-report.md");
    std::fs::write(&out, &report).unwrap();
    assert!(
        ipc_after <= ipc_before,
        "iceoryx2 files left: {ipc_before} before, {ipc_after} after"
    );
    let _ = std::fs::remove_dir_all(&root);
}
