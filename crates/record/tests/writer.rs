//! The writer on its own: a file being written holds every finished chunk (a killed
//! recorder loses at most the chunk it was filling), a finished file holds every step
//! and reads back, names the renderer that made it, and lossy recording drops and
//! counts rather than waits.

#![allow(clippy::unwrap_used)]

use marta_record::channels::{CHANNELS, SimClock};
use marta_record::proto::AgentEpisode;
use marta_record::{
    Compression, EpisodeMeta, Episodes, RecordSettings, Recorder, RecorderSpec, Recording,
    SceneStatics,
};
use marta_runtime::Message;
use marta_runtime::messages::{Frame, Salience, StepLog};

fn spec(dir: &std::path::Path, chunk_size: u64) -> RecorderSpec {
    RecorderSpec {
        settings: RecordSettings {
            episodes: Episodes::All,
            chunk_size,
            compression: Compression::Lz4,
            ..RecordSettings::default()
        },
        dir: dir.to_path_buf(),
        stage: 1,
        episodes: 1,
        clock: SimClock::new(0.2, 500),
        statics: SceneStatics::default(),
    }
}

/// A step with a 64×64 frame whose pixels depend on the step.
fn messages(step: u32) -> (Box<StepLog>, Box<Frame>, Box<Salience>) {
    let (mut log, mut f, mut s) = (StepLog::boxed(), Frame::boxed(), Salience::boxed());
    (f.width, f.height) = (64, 64);
    f.rgb
        .iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v = (i as u32 + step) as u8);
    f.camera[6] = 1.0;
    log.actions = 10;
    log.action = 1 + step % 10;
    for m in [&mut log.header, &mut f.header, &mut s.header] {
        m.episode = 1;
        m.step = step;
    }
    (log, f, s)
}

fn temp(name: &str) -> std::path::PathBuf {
    // In `marta-tests`, which `make test` removes after a passing run.
    let d = std::env::temp_dir()
        .join("marta-tests")
        .join(format!("record-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_file_being_written_holds_every_chunk_but_the_open_one() {
    let dir = temp("open-chunk");
    let mut rec = Recorder::new(spec(&dir, 4096)).unwrap();
    rec.begin(EpisodeMeta {
        episode: 1,
        ..EpisodeMeta::default()
    })
    .unwrap();
    let steps = 30;
    for k in 0..steps {
        let (log, f, s) = messages(k);
        rec.step(&log, &f, &s).unwrap();
    }
    rec.sync().unwrap();
    // What a kill -9 now would leave: the `.part` file as it is on disk.
    let part = std::fs::read(dir.join("stage1-ep1.mcap.part")).unwrap();
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let readable = mcap::MessageStream::new_with_options(&part, options)
        .unwrap()
        .map_while(Result::ok)
        .count();
    let per_step = CHANNELS.len() - 1;
    let logged = steps as usize * per_step;
    // Every message is bigger than a chunk or close to it: at most one step's worth is
    // still in the open chunk.
    assert!(
        readable + per_step >= logged,
        "{readable} of {logged} messages readable"
    );
    assert!(readable < logged, "the open chunk is not on disk yet");
    rec.end(AgentEpisode::default()).unwrap();
    let stats = rec.finish().unwrap();
    assert_eq!(stats.steps, u64::from(steps));
    let r = Recording::open(&dir.join("stage1-ep1.mcap")).unwrap();
    let recorded = r.steps().unwrap();
    assert_eq!(recorded.len(), steps as usize);
    for (k, s) in recorded.iter().enumerate() {
        assert_eq!(
            s.frame.as_ref().unwrap().rgb,
            messages(k as u32).1.rgb[..3 * 64 * 64]
        );
    }
    assert!(!dir.join("stage1-ep1.mcap.part").exists());
}

#[test]
fn an_unfinished_episode_is_finalised_as_incomplete() {
    let dir = temp("unfinished");
    let mut rec = Recorder::new(spec(&dir, 1 << 20)).unwrap();
    rec.begin(EpisodeMeta {
        episode: 1,
        ..EpisodeMeta::default()
    })
    .unwrap();
    let (log, f, s) = messages(0);
    rec.step(&log, &f, &s).unwrap();
    rec.finish().unwrap();
    let r = Recording::open(&dir.join("stage1-ep1.mcap")).unwrap();
    let end = r.metadata("marta.end").unwrap();
    assert_eq!(
        (end["complete"].as_str(), end["steps"].as_str()),
        ("false", "1")
    );
}

#[test]
fn lossy_recording_drops_and_counts_instead_of_waiting() {
    let dir = temp("lossy");
    let mut s = spec(&dir, 1 << 20);
    s.settings.lossy = true;
    s.settings.compression = Compression::Zstd;
    let mut rec = Recorder::new(s).unwrap();
    rec.begin(EpisodeMeta {
        episode: 1,
        ..EpisodeMeta::default()
    })
    .unwrap();
    let sent = 2000;
    for k in 0..sent {
        let (log, f, s) = messages(k % 500);
        rec.step(&log, &f, &s).unwrap();
    }
    rec.end(AgentEpisode::default()).unwrap();
    let stats = rec.finish().unwrap();
    // Nothing is lost unaccounted: every step was either written or counted.
    assert_eq!(stats.steps + stats.dropped, u64::from(sent));
    assert!(stats.dropped > 0, "a writer this far behind drops steps");
    let r = Recording::open(&dir.join("stage1-ep1.mcap")).unwrap();
    assert_eq!(
        r.metadata("marta.end").unwrap()["dropped"],
        stats.dropped.to_string()
    );
}

#[test]
fn a_file_names_the_renderer_that_made_it_and_an_older_one_names_none() {
    let id = marta_sim::RenderIdentity {
        backend: marta_sim::Backend::Gl,
        adapter: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
    };
    for (name, render) in [("identity", Some(id)), ("no-identity", None)] {
        let dir = temp(name);
        let mut rec = Recorder::new(spec(&dir, 1 << 20)).unwrap();
        rec.begin(EpisodeMeta {
            episode: 1,
            render: render.clone(),
            ..EpisodeMeta::default()
        })
        .unwrap();
        rec.finish().unwrap();
        let r = Recording::open(&dir.join("stage1-ep1.mcap")).unwrap();
        assert_eq!(r.render_identity().unwrap(), render);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
