//! `marta claims` on small synthetic runs: "holds" and "fails" by the per-seed rule,
//! the interval rule from 10 seeds, no verdict under 5 seeds, and bad input.

#![allow(clippy::unwrap_used)]

use marta_app::store::metrics::{MetricsRow, MetricsWriter};
use marta_e2e::{marta, repo, temp};
use marta_runtime::EpisodeSummary;
use marta_vocab::{EpisodeEnd, Stage};
use std::path::Path;
use std::process::Command;

/// Writes `dir/<stage folder>/metrics.csv` with 20 episodes of `steps` steps and
/// `reward` reward each.
fn stage(dir: &Path, folder: &str, st: Stage, reward: f32, steps: u32) {
    let d = dir.join(folder);
    std::fs::create_dir_all(&d).unwrap();
    let mut w = MetricsWriter::new(std::fs::File::create(d.join("metrics.csv")).unwrap());
    w.write_header(st).unwrap();
    for episode in 1..=20 {
        let mut e = EpisodeSummary::new(episode);
        (e.steps, e.reward, e.end) = (steps, reward, Some(EpisodeEnd::MaxSteps));
        let row = MetricsRow::new(st, &e, 1).unwrap();
        w.write(&row).unwrap();
    }
}

/// A synthetic curriculum of one seed: (reward, steps) of stage 1, reuse 2 and 3,
/// scratch 2 and 3.
fn seed(dir: &Path, figures: [(f32, u32); 5]) {
    let folders = [
        ("stage1", Stage::One),
        ("reuse-stage2", Stage::Two),
        ("reuse-stage3", Stage::Three),
        ("scratch-stage2", Stage::Two),
        ("scratch-stage3", Stage::Three),
    ];
    for ((folder, st), (reward, steps)) in folders.into_iter().zip(figures) {
        stage(dir, folder, st, reward, steps);
    }
    // The run's curriculum declares its stages and claims, as a run writes it.
    std::fs::copy(repo("configs/curriculum.toml"), dir.join("curriculum.toml")).unwrap();
}

fn claims(args: &[&Path]) -> (Option<i32>, String) {
    let out = Command::new(marta())
        .arg("claims")
        .args(args)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code(), text)
}

/// The verdict column of claim `n`.
fn verdict(text: &str, n: u8) -> String {
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("| {n} |")))
        .unwrap();
    line.rsplit('|').nth(1).unwrap().trim().to_string()
}

const PAPER: [(f32, u32); 5] = [
    (100.0, 200),
    (150.0, 300),
    (200.0, 400),
    (50.0, 100),
    (60.0, 150),
];

#[test]
fn five_seeds_that_all_agree_make_every_claim_hold() {
    let root = temp("claims", "all");
    for k in 0..5 {
        seed(&root.join(format!("seed-{k}")), PAPER);
    }
    let (code, text) = claims(&[&root]);
    assert_eq!(code, Some(0), "{text}");
    for n in 1..=8 {
        assert_eq!(verdict(&text, n), "**holds**", "{text}");
    }
    assert!(text.contains("5/5"), "{text}");
}

#[test]
fn one_disagreeing_seed_of_five_still_holds_two_do_not() {
    let root = temp("claims", "split");
    // Seed 0 and 1 have reuse stage 3 shorter than reuse stage 2 (claim 4 against),
    // seed 0 alone has scratch stage 2 above reuse stage 2 in steps (claim 6 against).
    let mut against4 = PAPER;
    against4[2].1 = 250;
    let mut against46 = against4;
    against46[3].1 = 350;
    let runs: Vec<_> = (0..5).map(|k| root.join(format!("s{k}"))).collect();
    seed(&runs[0], against46);
    seed(&runs[1], against4);
    for r in &runs[2..] {
        seed(r, PAPER);
    }
    let refs: Vec<&Path> = runs.iter().map(|p| p.as_path()).collect();
    let (code, text) = claims(&refs);
    assert_eq!(code, Some(1), "{text}");
    assert!(verdict(&text, 4).starts_with("fails ("), "{text}");
    assert!(text.contains("| 4 |") && text.contains("3/5"), "{text}");
    assert_eq!(verdict(&text, 6), "**holds**", "{text}");
    assert_eq!(verdict(&text, 3), "**holds**", "{text}");
    assert!(text.contains("1 of 8 claims fail"), "{text}");
}

#[test]
fn a_mean_in_the_wrong_order_fails_even_when_most_seeds_agree() {
    let root = temp("claims", "mean");
    // Four seeds barely agree on claim 8; one disagrees by far, so the mean is reversed.
    let mut far = PAPER;
    far[4].1 = 4000;
    let runs: Vec<_> = (0..5).map(|k| root.join(format!("s{k}"))).collect();
    seed(&runs[0], far);
    for r in &runs[1..] {
        seed(r, PAPER);
    }
    let refs: Vec<&Path> = runs.iter().map(|p| p.as_path()).collect();
    let (code, text) = claims(&refs);
    assert_eq!(code, Some(1));
    assert!(text.contains("4/5"), "{text}");
    assert_eq!(
        verdict(&text, 8),
        "fails (the means are not ordered as claimed)",
        "{text}"
    );
}

#[test]
fn one_seed_gives_the_direction_and_no_verdict_never_fails() {
    let root = temp("claims", "few");
    // Claim 4 points the other way in this seed.
    let mut against4 = PAPER;
    against4[2].1 = 250;
    seed(&root, against4);
    let (code, text) = claims(&[&root]);
    assert_eq!(code, Some(1), "{text}");
    assert!(!text.contains("fail"), "{text}");
    assert_eq!(
        verdict(&text, 1),
        "direction agrees; a verdict needs 5 seeds",
        "{text}"
    );
    assert_eq!(
        verdict(&text, 4),
        "direction disagrees; a verdict needs 5 seeds",
        "{text}"
    );
    // The mean difference is printed, without an interval over one seed.
    assert!(text.contains("+50.0 (no interval under 5 seeds)"), "{text}");
    assert!(text.contains("150.0 > 100.0"), "{text}");
    assert!(text.contains("no verdict with 1 seed(s)"), "{text}");
}

/// Ten seeds of the paper's figures, but claim 1 (reuse stage 2 above stage 1 in
/// reward) is ahead by `win` in eight seeds and behind by `lose` in two.
fn ten_seeds(root: &Path, win: f32, lose: f32) -> Vec<std::path::PathBuf> {
    (0..10)
        .map(|k| {
            let mut f = PAPER;
            f[1].0 = if k < 8 { f[0].0 + win } else { f[0].0 - lose };
            let dir = root.join(format!("seed-{k}"));
            seed(&dir, f);
            dir
        })
        .collect()
}

/// The difference column of claim `n`.
fn difference(text: &str, n: u8) -> String {
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("| {n} |")))
        .unwrap();
    line.split('|').nth(5).unwrap().trim().to_string()
}

#[test]
fn from_ten_seeds_eight_agreeing_seeds_need_an_interval_above_zero() {
    let root = temp("claims", "wide");
    ten_seeds(&root, 1.0, 3.0);
    let (code, text) = claims(&[&root]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("| 8/10 |"), "{text}");
    assert_eq!(
        verdict(&text, 1),
        "fails (the 95% interval of the difference reaches 0)",
        "{text}"
    );
    // The mean is ordered as claimed (+0.2) but the interval spans 0.
    let d = difference(&text, 1);
    assert!(d.starts_with("+0.2 [-"), "{d}");
    assert!(text.contains("1 of 8 claims fail"), "{text}");
    for n in 2..=8 {
        assert_eq!(verdict(&text, n), "**holds**", "{text}");
    }
}

#[test]
fn from_ten_seeds_eight_agreeing_seeds_with_an_interval_above_zero_hold() {
    let root = temp("claims", "narrow");
    ten_seeds(&root, 10.0, 1.0);
    let (code, text) = claims(&[&root]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("| 8/10 |"), "{text}");
    assert_eq!(verdict(&text, 1), "**holds**", "{text}");
    let d = difference(&text, 1);
    assert!(d.starts_with("+7.8 [+"), "{d}");
    assert!(text.contains("all 8 claims hold"), "{text}");
}

#[test]
fn a_folder_that_is_not_a_run_or_a_bad_metrics_file_is_exit_2() {
    let root = temp("claims", "bad");
    std::fs::create_dir_all(&root).unwrap();
    let (code, text) = claims(&[&root]);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("not a curriculum run"), "{text}");
    seed(&root, PAPER);
    std::fs::write(root.join("reuse-stage2/metrics.csv"), "garbage\n").unwrap();
    let (code, text) = claims(&[&root]);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("reuse-stage2/metrics.csv"), "{text}");
}
