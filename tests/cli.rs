//! The `marta` binary end to end: bad input gets exit code 2 and a message naming the
//! file and the key; `render` writes pictures that decode.

#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn marta(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(marta_e2e::marta());
    c.args(args)
        .env_remove("MARTA_BACKEND")
        .env("RUST_LOG", "warn");
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().expect("marta runs")
}

fn temp_dir_path(name: &str) -> PathBuf {
    marta_e2e::temp_path("cli", name)
}

fn temp_dir(name: &str) -> PathBuf {
    let d = marta_e2e::temp("cli", name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn repo_file(rel: &str) -> String {
    marta_e2e::repo(rel).to_string_lossy().into_owned()
}

/// `marta render <stage file> --out <test folder> --steps <steps>` with `envs`.
fn render(test: &str, stage: u8, steps: &str, envs: &[(&str, &str)]) -> Output {
    let dir = temp_dir(test);
    marta(
        &[
            "render",
            &repo_file(&format!("configs/stage{stage}.toml")),
            "--out",
            dir.to_str().unwrap(),
            "--steps",
            steps,
        ],
        envs,
    )
}

/// Writes stage1.toml with `edit` applied and runs `config check` on it.
fn check_edited(name: &str, edit: impl Fn(String) -> String) -> (i32, String, PathBuf) {
    let base = std::fs::read_to_string(repo_file("configs/stage1.toml")).unwrap();
    let dir = temp_dir(name);
    let path = dir.join("bad.toml");
    std::fs::write(&path, edit(base)).unwrap();
    let out = marta(&["config", "check", path.to_str().unwrap()], &[]);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        path,
    )
}

#[test]
fn the_stage_configs_are_valid() {
    for n in 1..=3 {
        let out = marta(
            &[
                "config",
                "check",
                &repo_file(&format!("configs/stage{n}.toml")),
            ],
            &[],
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(String::from_utf8_lossy(&out.stdout).contains(&format!("stage = {n}")));
    }
}

#[test]
fn config_check_knows_every_kind_of_config_file() {
    let mut files: Vec<(String, &str)> = vec![
        (repo_file("configs/curriculum.toml"), "curriculum file"),
        (repo_file("configs/study.toml"), "study file"),
        (repo_file("configs/stage2.toml"), "stage file"),
    ];
    for exp in ["1A", "1B", "1C", "2A", "2B", "2C", "3A", "3B"] {
        files.push((
            repo_file(&format!("configs/validate/{exp}.toml")),
            "validation scenario",
        ));
    }
    for (f, kind) in files {
        let out = marta(&["config", "check", &f], &[]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(text.contains(&format!("a valid {kind}")), "{f}: {text}");
    }
    // A scenario with a typo is still told apart as a scenario and its key named.
    let dir = temp_dir("kinds");
    let bad = dir.join("1A.toml");
    let text = std::fs::read_to_string(repo_file("configs/validate/1A.toml")).unwrap();
    let stage = repo_file("configs/stage1.toml");
    let text = text
        .replace("episodes = 100", "episodez = 100")
        .replace("\"../stage1.toml\"", &format!("{stage:?}"));
    std::fs::write(&bad, text).unwrap();
    let out = marta(&["config", "check", bad.to_str().unwrap()], &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("episodez"));
}

#[test]
fn an_output_folder_that_cannot_be_made_is_exit_2_naming_it() {
    let stage = repo_file("configs/stage1.toml");
    for args in [
        vec![
            "train",
            &stage,
            "--episodes",
            "1",
            "--transport",
            "inproc",
            "--out",
            "/dev/null/run",
        ],
        vec!["render", &stage, "--out", "/dev/null/run"],
    ] {
        let out = marta(&args, &[]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("/dev/null/run"), "{err}");
    }
}

#[test]
fn unknown_key_is_exit_2_naming_file_and_key() {
    let (code, err, path) = check_edited("unknown", |s| {
        s.replace("[camera]\n", "[camera]\nwidht = 64\n")
    });
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(path.to_str().unwrap()) && err.contains("widht"),
        "{err}"
    );
}

#[test]
fn negative_size_is_exit_2_naming_the_key() {
    let (code, err, path) = check_edited("negative", |s| {
        s.replace("min_size = 0.1", "min_size = -0.1")
    });
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(path.to_str().unwrap()) && err.contains("world.blocks.min_size"),
        "{err}"
    );
    let (code, err, _) = check_edited("negative-arena", |s| {
        s.replace("arena_size = 6.0", "arena_size = -6.0")
    });
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("world.arena_size"), "{err}");
}

#[test]
fn fov_out_of_range_is_exit_2_naming_the_key() {
    for fov in ["0.0", "180.0", "-10.0", "200.0"] {
        let (code, err, _) = check_edited(&format!("fov{fov}"), |s| {
            s.replace("fov_deg = 45.0", &format!("fov_deg = {fov}"))
        });
        assert_eq!(code, 2, "{fov}: {err}");
        assert!(err.contains("camera.fov_deg"), "{err}");
    }
}

#[test]
fn resolution_not_a_multiple_of_16_is_exit_2_naming_the_key() {
    let (code, err, _) = check_edited("res", |s| s.replace("width = 64", "width = 100"));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("camera.width"), "{err}");
}

#[test]
fn wrong_type_and_missing_file_are_exit_2() {
    let (code, err, _) = check_edited("type", |s| s.replace("width = 64", "width = \"wide\""));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("width"), "{err}");
    let out = marta(&["config", "check", "/nonexistent/stage9.toml"], &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/stage9.toml"));
}

#[test]
fn bad_backend_variable_is_exit_2() {
    let out = render("badenv", 1, "1", &[("MARTA_BACKEND", "metal2")]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("MARTA_BACKEND"));
}

#[test]
fn no_adapter_is_a_clear_error_listing_the_backends_tried() {
    let out = render(
        "noadapter",
        1,
        "1",
        &[
            ("MARTA_BACKEND", "vulkan"),
            ("VK_ICD_FILENAMES", "/nonexistent.json"),
            ("VK_DRIVER_FILES", "/nonexistent.json"),
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no graphics adapter found; backends tried: vulkan"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn render_writes_four_pngs_that_decode() {
    let out = render("render", 2, "20", &[]);
    let dir = temp_dir_path("render");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (name, side) in [
        ("camera", 256),
        ("depth", 256),
        ("ids", 256),
        ("overview", 512),
    ] {
        let f = std::fs::File::open(dir.join(format!("{name}.png"))).unwrap();
        let mut r = png::Decoder::new(std::io::BufReader::new(f))
            .read_info()
            .unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (side, side), "{name}");
        // Not a blank picture.
        assert!(buf.chunks(3).any(|p| p != &buf[..3]), "{name} is uniform");
    }
}

#[test]
fn a_headless_run_prints_no_wayland_error_and_no_colour_codes_into_a_pipe() {
    // Without a desktop session (no XDG_RUNTIME_DIR), on every backend.
    for backend in ["gl", "auto"] {
        let mut c = Command::new(marta_e2e::marta());
        c.args([
            "render",
            &repo_file("configs/stage1.toml"),
            "--steps",
            "1",
            "--out",
        ])
        .arg(temp_dir(&format!("quiet-{backend}")))
        .env("MARTA_BACKEND", backend)
        .env("RUST_LOG", "info")
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT");
        let out = c.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert!(err.contains("renderer adapter"), "{err}");
        assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
        assert!(!err.contains('\u{1b}'), "colour codes in a pipe: {err}");
    }
}

/// Every value of every reading the study varies is accepted by `config check`, and a
/// value outside them is refused with exit 2, naming the key.
#[test]
fn config_check_accepts_every_reading_and_names_a_bad_one() {
    let readings: [(&str, &[&str]); 7] = [
        ("curiosity_mode", &["reward", "choice", "off"]),
        ("curiosity_scope", &["episode", "state", "memory"]),
        ("motor_reward", &["emerge", "toward"]),
        ("attentional_actions", &["fovea", "winner-fovea"]),
        ("top_down_credit", &["every-step", "on-action"]),
        ("goals", &["config", "winner"]),
        ("limits", &["end", "clamp"]),
    ];
    let stage3 = std::fs::read_to_string(repo_file("configs/stage3.toml")).unwrap();
    let dir = temp_dir("readings");
    let with = |key: &str, value: &str| {
        let line = stage3
            .lines()
            .find(|l| l.starts_with(&format!("{key} = ")))
            .unwrap_or_else(|| panic!("stage3.toml sets {key}"));
        let path = dir.join(format!("{key}-{value}.toml"));
        std::fs::write(&path, stage3.replace(line, &format!("{key} = \"{value}\""))).unwrap();
        marta(&["config", "check", path.to_str().unwrap()], &[])
    };
    for (key, values) in readings {
        for value in values {
            let out = with(key, value);
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{key} = {value}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(
                text.contains(&format!("{key} = \"{value}\"")),
                "{key} = {value}: {text}"
            );
        }
        let out = with(key, "sometimes");
        assert_eq!(out.status.code(), Some(2), "{key} = sometimes");
        assert!(String::from_utf8_lossy(&out.stderr).contains(key), "{key}");
    }
    for (edit, value, ok) in [
        ("top_down_gain = 4.0", "top_down_gain = 1.0", true),
        ("top_down_gain = 4.0", "top_down_gain = -1.0", false),
        ("fov_deg = 60.0", "fov_deg = 45.0", true),
        ("fov_deg = 60.0", "fov_deg = 400.0", false),
    ] {
        let path = dir.join("numbers.toml");
        std::fs::write(&path, stage3.replacen(edit, value, 1)).unwrap();
        let out = marta(&["config", "check", path.to_str().unwrap()], &[]);
        assert_eq!(out.status.success(), ok, "{value}");
        if !ok {
            assert_eq!(out.status.code(), Some(2), "{value}");
            let key = value.split(' ').next().unwrap();
            assert!(
                String::from_utf8_lossy(&out.stderr).contains(key),
                "{value}"
            );
        }
    }
}

#[test]
fn config_check_resolves_the_motor_and_top_down_readings_and_names_a_bad_one() {
    let out = marta(&["config", "check", &repo_file("configs/stage3.toml")], &[]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(text.contains("motor_reward = \"edge\""), "{text}");
    assert!(text.contains("top_down_reward = \"feature\""), "{text}");
    let default = |key: &str| {
        if key == "motor_reward" {
            "edge"
        } else {
            "feature"
        }
    };
    for (key, value) in [
        ("top_down_reward", "band"),
        ("top_down_reward", "off"),
        ("motor_reward", "emerge"),
        ("motor_reward", "toward"),
        ("top_down_reward", "bogus"),
        ("motor_reward", "bogus"),
    ] {
        let (code, err, path) = check_edited(&format!("{key}-{value}"), |s| {
            s.replace(
                &format!("{key} = \"{}\"", default(key)),
                &format!("{key} = \"{value}\""),
            )
        });
        if value == "bogus" {
            assert_eq!(code, 2, "{err}");
            let named =
                err.contains(path.to_str().unwrap()) && err.contains(&format!("cognition.{key}"));
            assert!(named, "{err}");
        } else {
            assert_eq!(code, 0, "{key} = {value}: {err}");
        }
    }
}

#[test]
fn a_curriculum_with_the_authors_mechanics_profile_runs_and_resolves_every_setting() {
    let out = temp_dir_path("profile");
    let run = marta(
        &[
            "curriculum",
            &repo_file("configs/curriculum.toml"),
            "--profile",
            "authors-mechanics",
            "--episodes",
            "3",
            "--transport",
            "inproc",
            "--set",
            "record.episodes=\"none\"",
            "--out",
            out.to_str().unwrap(),
        ],
        &[("MARTA_BACKEND", "gl")],
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for dir in ["stage1", "reuse-stage2", "reuse-stage3", "scratch-stage3"] {
        let cfg = std::fs::read_to_string(out.join(dir).join("config.toml")).unwrap();
        for line in [
            "limits = \"clamp\"",
            "fall_pitch = 0.6",
            "penalty = -100.0",
            "max_steps_penalty = -100.0",
            "step_reward = 1.0",
            "neck_step = 0.1",
            "alpha = 0.5",
            "gamma = 0.9",
            "top_down_reward = \"off\"",
        ] {
            assert!(cfg.contains(line), "{dir}: {line}");
        }
        let attentional = if dir.ends_with("stage3") {
            "1.0"
        } else {
            "0.0"
        };
        assert!(
            cfg.contains(&format!("attentional_reward = {attentional}")),
            "{dir}"
        );
    }
    let bad = marta(
        &["curriculum", "--profile", "nonesuch", "--episodes", "1"],
        &[],
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("nonesuch"));
    std::fs::remove_dir_all(&out).unwrap();
}
