//! Stage 4 (ours, not the paper's) end to end: its file checks, its curriculum trains
//! stages 1–4 in both arms and lists claims 9–10, validation 4A prints every policy,
//! the renderer draws the screen, and a stage-4 study writes its section of the
//! results page.

#![allow(clippy::unwrap_used)]

use marta_e2e::{marta, repo, temp};
use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    // From the repository, whose configs/validate holds the scenarios.
    let out = Command::new(marta())
        .current_dir(repo("."))
        .env("MARTA_BACKEND", "gl")
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "marta {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn text(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn the_stage4_curriculum_trains_four_stages_in_both_arms_and_validates_4a_with_every_policy() {
    run(&["config", "check", path(&repo("configs/stage4.toml"))]);
    let dir = temp("stage4", "curriculum");
    let curriculum = repo("configs/curriculum-4.toml");
    let out = text(&run(&[
        "curriculum",
        path(&curriculum),
        "--episodes",
        "3",
        "--out",
        path(&dir),
    ]));
    for row in ["| reuse | stage4 | 3 |", "| scratch | stage4 | 3 |"] {
        assert!(out.contains(row), "no `{row}` in the summary:\n{out}");
    }
    let claims = std::fs::read_to_string(dir.join("claims.md")).unwrap();
    for line in [
        "| 9 | reuse-stage4 > scratch-stage4 | Reward",
        "| 10 | reuse-stage4 > scratch-stage4 | Reacquired",
    ] {
        assert!(claims.contains(line), "no `{line}`:\n{claims}");
    }
    let header = std::fs::read_to_string(dir.join("reuse-stage4/metrics.csv")).unwrap();
    assert!(
        header
            .lines()
            .next()
            .unwrap()
            .ends_with(",r_bonus,r_reacquire,reappeared")
    );
    let table = text(&run(&[
        "validate",
        path(&dir),
        "--experiment",
        "4A",
        "--episodes",
        "3",
    ]));
    for policy in [
        "| 4A | learned |",
        "| 4A | random |",
        "| 4A | still (reference) |",
        "| 4A | stage 3 memory |",
        "| 4A | tracker (control, reads ground truth) |",
        "| 4A | averter (control, reads ground truth) |",
    ] {
        assert!(table.contains(policy), "no `{policy}`:\n{table}");
    }
}

#[test]
fn the_renderer_draws_the_screen_with_its_id_and_attention_runs_on_it() {
    let dir = temp("stage4", "render");
    run(&[
        "render",
        path(&repo("configs/stage4.toml")),
        "--out",
        path(&dir),
        "--steps",
        "2",
    ]);
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.join("ids.png")).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let screen = [90u8, 70, 50];
    let pixels = buf[..info.buffer_size()]
        .chunks(3)
        .filter(|p| *p == screen)
        .count();
    assert!(pixels > 1000, "{pixels} screen pixels in the id mask");
    // Attention runs on the same frames: the screen is in what it saw.
    let maps = temp("stage4", "attention");
    run(&[
        "attention",
        path(&repo("configs/stage4.toml")),
        "--out",
        path(&maps),
    ]);
    assert!(maps.join("panel.png").exists() && maps.join("salience.png").exists());
}

#[test]
fn a_stage4_study_writes_its_section_of_the_results_page_in_place() {
    let study = temp("stage4", "study");
    run(&[
        "study",
        path(&repo("configs/study-4.toml")),
        "--seeds",
        "1",
        "--episodes",
        "2",
        "--out",
        path(&study),
    ]);
    let seed = study.join("default/seed-1");
    run(&[
        "validate",
        path(&seed),
        "--experiment",
        "4A,4B",
        "--episodes",
        "2",
    ]);
    let page = study.join("page/results.md");
    std::fs::create_dir_all(page.parent().unwrap()).unwrap();
    std::fs::write(&page, "# Results\n\nthe paper's part\n").unwrap();
    for _ in 0..2 {
        run(&["report", "--stage4", path(&study), "--results", path(&page)]);
    }
    let text = std::fs::read_to_string(&page).unwrap();
    assert!(text.starts_with("# Results\n\nthe paper's part\n"));
    assert_eq!(
        text.matches("<!-- stage 4: generated, begin -->").count(),
        1
    );
    for part in [
        "| 9 | reuse-stage4 > scratch-stage4 | Reward",
        "| 10 | reuse-stage4 > scratch-stage4 | Reacquired",
        "reuse-stage4 (trace) > reuse-stage4 (no trace)",
        "| 4A | reacquired |",
        "| 4B | search |",
        "Does the trace help?",
    ] {
        assert!(text.contains(part), "no `{part}`:\n{text}");
    }
    assert!(study.join("page/img/stage4-results.png").exists());
}
