//! Recordings: a recorded episode reads back against its own schemas, its content
//! matches what the actors exchanged, faults lose nothing, `marta replay` verifies a
//! recording against its re-simulation, the live view serves the channels, and bad
//! files are exit 2.

#![allow(clippy::unwrap_used)]

use marta_app::hosting::record::RunRecorder;
use marta_app::store::config::StageConfig;
use marta_e2e::{actor_pid, repo, rows, wait_for};
use marta_record::Recording;
use marta_record::channels::{self, CHANNELS};
use marta_runtime::StepSink;
use marta_runtime::messages::salience_flags;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn temp(name: &str) -> PathBuf {
    marta_e2e::temp("recording", name)
}

fn marta(args: &[&str]) -> Command {
    let mut c = Command::new(marta_e2e::marta());
    c.args(args).env("RUST_LOG", "warn");
    c
}

fn train(out: &Path, transport: &str, episodes: u32, extra: &[&str]) -> Command {
    let mut c = marta(&["train", repo("configs/stage1.toml").to_str().unwrap()]);
    c.args([
        "--episodes",
        &episodes.to_string(),
        "--transport",
        transport,
    ])
    .args(["--out", out.to_str().unwrap()])
    .args(extra);
    c
}

fn ok(mut c: Command) -> Output {
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn recording(run: &Path, episode: u32) -> PathBuf {
    run.join("recordings")
        .join(format!("stage1-ep{episode}.mcap"))
}

fn metrics_steps(run: &Path) -> Vec<u64> {
    marta_app::store::metrics::read(&run.join("metrics.csv"))
        .unwrap()
        .iter()
        .map(|r| u64::from(r.steps))
        .collect()
}

#[test]
fn a_recorded_episode_reads_back_against_its_own_schemas() {
    let run = temp("readback");
    // Small chunks, so that the file has many and every one is checked.
    ok(train(
        &run,
        "inproc",
        2,
        &["--record", "all", "--set", "record.chunk_size=65536"],
    ));
    let steps = metrics_steps(&run);
    let file = recording(&run, 2);
    let bytes = std::fs::read(&file).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert!(
        summary.chunk_indexes.len() > 3,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    let options = mcap::read::Options::ValidateChunkCrcs.into();
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    for m in mcap::MessageStream::new_with_options(&bytes, options).unwrap() {
        let m = m.unwrap();
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "protobuf");
        let pool = prost_reflect::DescriptorPool::decode(&schema.data[..]).unwrap();
        let desc = pool.get_message_by_name(&schema.name).unwrap();
        let msg = prost_reflect::DynamicMessage::decode(desc, &m.data[..]).unwrap_or_else(|e| {
            panic!(
                "{} does not decode as {}: {e}",
                m.channel.topic, schema.name
            )
        });
        if schema.name == "foxglove.RawImage" {
            let get = |f: &str| msg.get_field_by_name(f).unwrap().into_owned();
            let (w, h) = (
                get("width").as_u32().unwrap(),
                get("height").as_u32().unwrap(),
            );
            let encoding = get("encoding").as_str().unwrap().to_string();
            let data = get("data").as_bytes().unwrap().len() as u32;
            let (ew, eh, enc, bpp) = match m.channel.topic.as_str() {
                channels::CAMERA_RGB => (64, 64, "rgb8", 3),
                channels::CAMERA_DEPTH => (64, 64, "32FC1", 4),
                channels::CAMERA_IDS => (64, 64, "16UC1", 2),
                _ => (16, 16, "32FC1", 4),
            };
            assert_eq!(
                (w, h, encoding.as_str(), data),
                (ew, eh, enc, ew * eh * bpp),
                "{}",
                m.channel.topic
            );
        }
        *counts.entry(m.channel.topic.clone()).or_default() += 1;
    }
    // One message per step the agent saw, the step that ended the episode included.
    for topic in CHANNELS.iter().filter(|t| **t != channels::AGENT_EPISODE) {
        assert_eq!(counts.get(*topic), Some(&(steps[1] + 1)), "{topic}");
    }
    assert_eq!(counts.get(channels::AGENT_EPISODE), Some(&1));
    // The episode message is the metrics row.
    let rec = Recording::open(&file).unwrap();
    let e = rec.episode().unwrap().unwrap();
    assert_eq!((e.episode, u64::from(e.steps)), (2, steps[1]));
    assert_eq!(rec.metadata("marta.end").unwrap()["complete"], "true");
}

#[test]
fn the_annotated_winner_is_the_frames_pixel_and_the_tf_yaw_is_the_joint_state() {
    let run = temp("content");
    std::fs::create_dir_all(&run).unwrap();
    let mut cfg = StageConfig::load(&repo("configs/stage1.toml")).unwrap();
    cfg.training.episodes = 1;
    cfg.record.episodes = marta_record::Episodes::All;
    let memory = marta_cognition::memory::ProceduralMemory::new(cfg.stage, cfg.stage.actions());
    let mut agent =
        marta_app::hosting::agent::inproc_agent(&cfg, memory, marta_cognition::Mode::Train)
            .unwrap();
    let mut sink = RunRecorder::new(&cfg, &run, None, "inproc").unwrap();
    let mut seen = Vec::new();
    let seed = marta_app::hosting::agent::world_seed(&cfg, 1);
    agent
        .run_episode(1, seed, |log, f, s| {
            sink.step(log, f, s).unwrap();
            let winner = (s.flags & salience_flags::WINNER != 0).then_some(s.winner_cell);
            seen.push((f.rgb[..3 * f.pixels()].to_vec(), f.width, winner, f.yaw));
        })
        .unwrap();
    sink.finish().unwrap();
    let steps = Recording::open(&recording(&run, 1))
        .unwrap()
        .steps()
        .unwrap();
    assert_eq!(steps.len(), seen.len());
    let mut winners = 0;
    for (rec, (rgb, width, winner, yaw)) in steps.iter().zip(&seen) {
        let frame = rec.frame.as_ref().unwrap();
        let annotated = marta_record::reader::annotated_winner(
            rec.winner.as_ref().unwrap(),
            frame.width,
            frame.height,
        );
        assert_eq!(annotated, *winner, "step {}", rec.step.step);
        if let Some(cell) = annotated {
            winners += 1;
            // The centre pixel of the annotated cell, in the recorded image and in the frame.
            let side = *width as usize / 16;
            let (row, col) = (cell as usize / 16, cell as usize % 16);
            let i = 3 * ((row * side + side / 2) * *width as usize + col * side + side / 2);
            assert_eq!(frame.rgb[i..i + 3], rgb[i..i + 3], "step {}", rec.step.step);
        }
        let tf = rec.tf.as_ref().unwrap();
        let t = tf
            .transforms
            .iter()
            .find(|t| t.child_frame_id == "yaw")
            .unwrap();
        let recorded = marta_record::reader::joint_angle(t, 'z');
        assert!(
            (recorded - f64::from(*yaw)).abs() < 1e-5,
            "yaw {recorded} vs {yaw}"
        );
    }
    assert!(winners > 10, "only {winners} steps had a winner");
}

fn run_files(dir: &Path) -> (String, Vec<u8>) {
    (
        std::fs::read_to_string(dir.join("metrics.csv")).unwrap(),
        std::fs::read(dir.join("stage1.qmem")).unwrap(),
    )
}

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir.join("recordings"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".mcap"))
        .collect()
}

#[test]
fn kill_9_of_the_recorder_mid_episode_changes_no_bit_and_keeps_the_finished_files() {
    let episodes = 8;
    let plain = temp("kill-plain");
    ok(train(&plain, "inproc", episodes, &["--record", "none"]));
    let run = temp("kill");
    let child = train(&run, "processes", episodes, &["--record", "all"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for("two episodes", Duration::from_secs(120), || rows(&run) >= 2);
    let pid = actor_pid(child.id(), "recorder").expect("the recorder runs");
    assert!(
        Command::new("kill")
            .args(["-9", &pid.to_string()])
            .status()
            .unwrap()
            .success()
    );
    let out = marta_e2e::finish(child, marta_e2e::CHILD_LIMIT);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{log}");
    assert!(
        log.contains("restarting from the last checkpoint"),
        "no restart: {log}"
    );
    assert_eq!(
        run_files(&run),
        run_files(&plain),
        "recording changed the run"
    );
    for k in 1..=episodes {
        let rec = Recording::open(&recording(&run, k)).unwrap();
        assert_eq!(
            rec.metadata("marta.end").unwrap()["complete"],
            "true",
            "episode {k}"
        );
        assert_eq!(rec.episode().unwrap().unwrap().episode, k);
    }
    assert!(leftovers(&run).is_empty(), "{:?}", leftovers(&run));
}

/// Regression: the launcher counted an episode done on its last step log while the
/// recorder was still finishing the episode's file, so a recorder killed in between
/// left a `.part` that no restart went back to. A metrics row now appears only once
/// the episode's recording is final.
#[test]
fn a_metrics_row_appears_only_once_its_recording_is_final() {
    let run = temp("row-after-file");
    let mut child = train(&run, "processes", 8, &["--record", "all"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (mut seen, t) = (0, Instant::now());
    while child.try_wait().unwrap().is_none() || seen < rows(&run) {
        assert!(
            t.elapsed() < marta_e2e::CHILD_LIMIT,
            "the run did not finish"
        );
        let now = rows(&run);
        for k in seen + 1..=now {
            assert!(
                recording(&run, k as u32).exists(),
                "row {k} before its recording"
            );
        }
        seen = now;
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(child.wait().unwrap().success());
    assert_eq!(seen, 8);
}

#[test]
fn ctrl_c_leaves_finalised_recordings() {
    let run = temp("ctrlc");
    let child = train(&run, "processes", 40, &["--record", "all"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Stop while an episode after the first is being recorded.
    let part = |k: usize| {
        let mut p = recording(&run, k as u32).into_os_string();
        p.push(".part");
        PathBuf::from(p)
    };
    wait_for("a second episode", Duration::from_secs(120), || {
        let k = rows(&run);
        k >= 1 && part(k + 1).exists()
    });
    marta_e2e::interrupt(child);
    let done = rows(&run) as u32;
    for k in 1..=done {
        let rec = Recording::open(&recording(&run, k)).unwrap();
        assert_eq!(rec.metadata("marta.end").unwrap()["complete"], "true");
    }
    // The episode the stop cut short is finalised too, and says whether it ended (the
    // recorder may have finished its file just before the stop reached the launcher).
    let cut = Recording::open(&recording(&run, done + 1)).unwrap();
    let ended = cut.episode().unwrap().is_some();
    assert_eq!(
        cut.metadata("marta.end").unwrap()["complete"],
        ended.to_string()
    );
    assert!(leftovers(&run).is_empty(), "{:?}", leftovers(&run));
}

#[test]
fn a_stage4_recording_has_the_screen_in_its_scene_and_verifies_bit_for_bit() {
    let run = temp("verify4");
    let mut c = marta(&["train", repo("configs/stage4.toml").to_str().unwrap()]);
    c.args([
        "--episodes",
        "2",
        "--transport",
        "processes",
        "--record",
        "2",
    ])
    .args(["--out", run.to_str().unwrap()]);
    ok(c);
    let file = run.join("recordings").join("stage4-ep2.mcap");
    let rec = Recording::open(&file).unwrap();
    assert!(
        rec.messages()
            .unwrap()
            .iter()
            .any(|(topic, _, _, data)| topic == "/scene"
                && String::from_utf8_lossy(data).contains("screen-0")),
        "no screen entity in /scene"
    );
    let out = ok(marta(&["replay", "--verify", file.to_str().unwrap()]));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("match the re-simulation bit for bit"),
        "{text}"
    );
}

#[test]
fn replay_verify_passes_and_names_the_step_when_the_memory_is_swapped() {
    let run = temp("verify");
    ok(train(&run, "processes", 3, &["--record", "2,3"]));
    let file = recording(&run, 3);
    let out = ok(marta(&["replay", "--verify", file.to_str().unwrap()]));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("/camera/rgb") && text.contains("episode 3:"),
        "{text}"
    );
    assert!(
        text.contains("match the re-simulation bit for bit"),
        "{text}"
    );
    // Episode 2's memory instead of episode 3's.
    let other = run.join("other.qmem");
    let rec = Recording::open(&recording(&run, 2)).unwrap();
    std::fs::write(&other, rec.attachment("memory.qmem").unwrap()).unwrap();
    let out = marta(&[
        "replay",
        "--verify",
        file.to_str().unwrap(),
        "--memory",
        other.to_str().unwrap(),
    ])
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("does not match the re-simulation") && err.contains("step "),
        "{err}"
    );
    // The frames and the panel come out as pictures.
    let png = run.join("png");
    ok(marta(&[
        "replay",
        file.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--step",
        "3",
    ]));
    assert!(png.join("step3-panel.png").exists() && png.join("step3-rgb.png").exists());
    ok(marta(&[
        "report",
        "--recording",
        file.to_str().unwrap(),
        "--step",
        "3",
    ]));
    assert!(file.with_extension("panel.png").exists());
}

/// A recording verifies on the renderer that made it: recorded on GL, `--verify` with no
/// `MARTA_BACKEND` renders on the stored GL (where lavapipe is installed, auto would
/// pick Vulkan); an explicit other backend is refused with exit 2, naming both
/// backends and the file.
#[test]
fn replay_verify_renders_on_the_recorded_backend_and_refuses_another() {
    let run = temp("backend");
    let mut t = train(&run, "inproc", 1, &["--record", "1"]);
    t.env("MARTA_BACKEND", "gl");
    ok(t);
    let file = recording(&run, 1);
    let stored = Recording::open(&file).unwrap().render_identity().unwrap();
    assert_eq!(stored.map(|id| id.backend), Some(marta_sim::Backend::Gl));
    let mut auto = marta(&["replay", "--verify", file.to_str().unwrap()]);
    auto.env_remove("MARTA_BACKEND");
    let text = String::from_utf8_lossy(&ok(auto).stdout).into_owned();
    assert!(
        text.contains("rendered with gl (") && text.contains("verified on gl ("),
        "{text}"
    );
    let mut other = marta(&["replay", "--verify", file.to_str().unwrap()]);
    other.env("MARTA_BACKEND", "vulkan");
    let out = other.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("stage1-ep1.mcap")
            && err.contains("rendered with gl")
            && err.contains("MARTA_BACKEND asks for vulkan"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&run);
}

#[test]
fn a_truncated_empty_or_foreign_file_is_exit_2() {
    let dir = temp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    ok(train(&dir.join("run"), "inproc", 1, &[]));
    let good = std::fs::read(recording(&dir.join("run"), 1)).unwrap();
    let cases = [
        ("empty.mcap", Vec::new(), "empty"),
        ("cut.mcap", good[..good.len() / 2].to_vec(), "truncated"),
        (
            "notes.mcap",
            b"not a recording at all".to_vec(),
            "not an MCAP file",
        ),
    ];
    for (name, bytes, says) in cases {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        let out = marta(&["replay", p.to_str().unwrap(), "--verify"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name) && err.contains(says), "{name}: {err}");
    }
    let missing = dir.join("absent.mcap");
    let out = marta(&["replay", missing.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_live_view_advertises_the_channels_and_sends_camera_frames() {
    let run = temp("live");
    let mut child: Child = train(
        &run,
        "inproc",
        200,
        &["--record", "none", "--live", "127.0.0.1:0"],
    )
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(url) = line.split("live view on ").nth(1) {
                let _ = tx.send(url.trim().to_string());
            }
        }
    });
    let url = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the live view starts");
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let mut request =
        tungstenite::client::IntoClientRequest::into_client_request(url.as_str()).unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, _) = tungstenite::connect(request).unwrap();
    let mut rgb = None;
    let mut advertised = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    let got_frame = loop {
        assert!(
            Instant::now() < deadline,
            "no /camera/rgb message; advertised {advertised:?}"
        );
        match ws.read().unwrap() {
            tungstenite::Message::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        advertised.push(c["topic"].as_str().unwrap().to_string());
                        if c["topic"] == channels::CAMERA_RGB {
                            assert_eq!(c["schemaName"], "foxglove.RawImage");
                            rgb = c["id"].as_u64();
                        }
                    }
                    if let Some(id) = rgb {
                        let sub = serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": id}]});
                        ws.send(tungstenite::Message::Text(sub.to_string().into()))
                            .unwrap();
                    }
                }
            }
            // A message data frame: opcode 1, then the subscription id.
            tungstenite::Message::Binary(b) if b.first() == Some(&1) => {
                break u32::from_le_bytes([b[1], b[2], b[3], b[4]]) == 7;
            }
            _ => {}
        }
    };
    let _ = child.kill();
    let _ = child.wait();
    assert!(got_frame);
    for topic in [
        channels::CAMERA_RGB,
        channels::AGENT_STEP,
        channels::TF,
        channels::WINNER,
    ] {
        assert!(
            advertised.iter().any(|t| t == topic),
            "{topic} not advertised: {advertised:?}"
        );
    }
}
