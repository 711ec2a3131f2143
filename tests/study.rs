//! `marta study` end to end: a bad variant is refused before anything runs, and a
//! small study stopped by Ctrl-C resumes into the same bits as the plain curricula.

#![allow(clippy::unwrap_used)]

use marta_e2e::{marta, repo, sha256, temp};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A study file in `dir` over `variants` (TOML `[[variant]]` tables), 3 episodes.
fn study_file(dir: &Path, variants: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let curriculum = repo("configs/curriculum.toml");
    let text = format!(
        "curriculum = {:?}\nseeds = 1\nepisodes = 3\njobs = 2\nvalidation_episodes = 1\nout = {:?}\n{variants}",
        curriculum.display().to_string(),
        dir.join("study").display().to_string()
    );
    let path = dir.join("study.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn study(args: &[&str]) -> Command {
    let mut c = Command::new(marta());
    c.arg("study")
        .args(args)
        .arg("--scenarios")
        .arg(repo("configs/validate"))
        .env("RUST_LOG", "warn");
    c
}

#[test]
fn a_bad_variant_override_is_exit_2_naming_the_variant_and_the_key() {
    let dir = temp("study", "bad");
    let f = study_file(
        &dir,
        "[[variant]]\nname = \"typo\"\nset = { \"cognition.curiosity_mod\" = \"off\" }\n",
    );
    let out = study(&[f.to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for part in ["study.toml", "variant `typo`", "cognition.curiosity_mod"] {
        assert!(err.contains(part), "{part}: {err}");
    }
    assert!(!dir.join("study").exists(), "nothing ran");
    let f = study_file(
        &dir,
        "[[variant]]\nname = \"range\"\nset = { \"attention.top_down_gain\" = -4.0 }\n",
    );
    let out = study(&[f.to_str().unwrap()]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("top_down_gain"));
}

fn rows(dir: &Path) -> usize {
    walk(dir)
        .iter()
        .filter(|p| p.ends_with("metrics.csv"))
        .map(|p| {
            std::fs::read_to_string(p)
                .map(|t| t.lines().count().saturating_sub(1))
                .unwrap_or(0)
        })
        .sum()
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn a_study_stopped_by_ctrl_c_resumes_into_the_bits_of_plain_curricula() {
    let dir = temp("study", "resume");
    let f = study_file(
        &dir,
        "[[variant]]\nname = \"default\"\n\n[[variant]]\nname = \"clamp\"\nset = { \"cognition.limits\" = \"clamp\" }\n",
    );
    let f = f.to_str().unwrap();
    let out = dir.join("study");
    let mut child = study(&[f])
        .process_group(0)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while rows(&out) < 2 && t.elapsed() < Duration::from_secs(300) {
        std::thread::sleep(Duration::from_millis(100));
    }
    Command::new("kill")
        .args(["-INT", "--", &format!("-{}", child.id())])
        .status()
        .unwrap();
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(130));
    // Run again without --resume: refused, nothing touched.
    let again = study(&[f]).output().unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
    let done = study(&[f, "--resume"]).output().unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let page = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(page.contains("| default | defaults |"), "{page}");
    assert!(page.contains("cognition.limits=\"clamp\""), "{page}");
    assert!(out.join("study.png").exists());
    for v in ["default", "clamp"] {
        assert!(out.join(v).join("seed-1").join("validation.csv").exists());
    }
    // The same variant as a plain curriculum gives the same files.
    let plain = dir.join("plain");
    let st = Command::new(marta())
        .args(["curriculum"])
        .arg(repo("configs/curriculum.toml"))
        .args(["--seed", "1", "--episodes", "3", "--transport", "inproc"])
        // A study's runs record nothing unless a variant asks.
        .args([
            "--set",
            "cognition.limits=clamp",
            "--record",
            "none",
            "--out",
        ])
        .arg(&plain)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for f in marta_app::running::curriculum::CurriculumConfig::default().folders() {
        let d = &f.dir;
        for file in ["metrics.csv", "config.toml"] {
            assert_eq!(
                sha256(&plain.join(d).join(file)),
                sha256(&out.join("clamp").join("seed-1").join(d).join(file)),
                "{d}/{file}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
