//! The fuzz corpus on stable: every file in `fuzz/corpus/<target>/` goes through its
//! loader without a panic, the real seeds among them are accepted, and a short
//! random pass (random bytes, and seeds with bytes flipped, cut or spliced) finds no
//! panic either. `make fuzz` runs the coverage-guided fuzzers on nightly.

#![allow(clippy::unwrap_used)]

use marta_app::running::inputs::Input;
use marta_e2e::repo;
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn corpus(input: Input) -> Vec<PathBuf> {
    let dir = repo("fuzz/corpus").join(input.name());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
}

fn seeds(input: Input) -> Vec<Vec<u8>> {
    corpus(input)
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect()
}

#[test]
fn the_corpus_replays_cleanly_and_its_real_seeds_are_accepted() {
    for input in Input::ALL {
        let files = corpus(input);
        assert!(!files.is_empty(), "{}: no corpus", input.name());
        let mut accepted = 0;
        for f in &files {
            accepted += usize::from(input.feed(&std::fs::read(f).unwrap()));
        }
        // The seeds named `seed-*` are real files: each must load.
        for f in files.iter().filter(|f| name(f).starts_with("seed-")) {
            assert!(input.feed(&std::fs::read(f).unwrap()), "{}", f.display());
        }
        assert!(
            accepted > 0,
            "{}: nothing in the corpus loads",
            input.name()
        );
    }
}

fn name(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().into_owned()
}

/// A seed changed: `n` bytes overwritten from `at`, then cut at `cut` (both modulo
/// the length).
fn mutate(seed: &[u8], at: usize, bytes: &[u8], cut: usize) -> Vec<u8> {
    let mut v = seed.to_vec();
    if v.is_empty() {
        return bytes.to_vec();
    }
    for (k, b) in bytes.iter().enumerate() {
        let i = (at + k) % v.len();
        v[i] = *b;
    }
    // Half the mutants keep their length, so that damage inside a file is reached.
    if cut % 2 == 1 {
        v.truncate(cut / 2 % (v.len() + 1));
    }
    v
}

/// The same cases on every run, so that `make test` is repeatable; the environment's
/// `PROPTEST_RNG_SEED` explores others (the fuzzers of `make fuzz` search wider).
fn rng_seed(input: Input) -> proptest::test_runner::RngSeed {
    match std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        Some(seed) => proptest::test_runner::RngSeed::Fixed(seed),
        None => proptest::test_runner::RngSeed::Fixed(0x6d61_7274_6100 + input as u64),
    }
}

fn random_pass(input: Input, cases: u32) {
    let s = seeds(input);
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases,
        failure_persistence: None,
        rng_seed: rng_seed(input),
        ..ProptestConfig::default()
    });
    let strategy = (
        proptest::collection::vec(any::<u8>(), 0..512),
        any::<usize>(),
        any::<usize>(),
        any::<usize>(),
        any::<bool>(),
    );
    runner
        .run(&strategy, |(bytes, which, at, cut, raw)| {
            let data = if raw || s.is_empty() {
                bytes
            } else {
                mutate(&s[which % s.len()], at, &bytes[..bytes.len().min(8)], cut)
            };
            input.feed(&data);
            Ok(())
        })
        .unwrap();
}

#[test]
fn random_config_bytes_never_panic() {
    random_pass(Input::Config, 300);
}

#[test]
fn random_memory_bytes_never_panic() {
    random_pass(Input::Memory, 300);
}

#[test]
fn random_message_bytes_never_panic() {
    random_pass(Input::Message, 300);
}

#[test]
fn random_mcap_bytes_never_panic() {
    random_pass(Input::Mcap, 100);
}

#[test]
fn random_metrics_bytes_never_panic() {
    random_pass(Input::Metrics, 300);
}

/// Writes the seeds of `fuzz/corpus` from real files (`make fuzz-corpus`): the
/// configs, a short run's memory, metrics and recording, and the messages of a few
/// lockstep steps.
#[test]
#[ignore = "writes the corpus seeds; run by `make fuzz-corpus`"]
fn write_the_seed_corpus() {
    use marta_runtime::messages::Message;
    let root = repo("fuzz/corpus");
    let put = |input: Input, name: &str, bytes: &[u8]| {
        let dir = root.join(input.name());
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(format!("seed-{name}")), bytes).unwrap();
    };
    for dir in ["configs", "configs/validate"] {
        for e in std::fs::read_dir(repo(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                put(Input::Config, &name(&p), &std::fs::read(&p).unwrap());
            }
        }
    }
    let run = marta_e2e::temp("corpus", "run");
    let st = std::process::Command::new(marta_e2e::marta())
        .args(["train", repo("configs/stage1.toml").to_str().unwrap(), "--episodes", "2"])
        .args(["--transport", "inproc", "--out", run.to_str().unwrap(), "--record", "last"])
        .args(["--set", "cognition.max_steps=12", "--set", "record.chunk_size=4096"])
        .args(["--set", r#"record.channels=["/agent/*", "/tf", "/attention/winner", "/attention/salience", "/camera/rgb"]"#])
        .env("RUST_LOG", "warn")
        .status()
        .unwrap();
    assert!(st.success());
    put(
        Input::Memory,
        "stage1.qmem",
        &std::fs::read(run.join("stage1.qmem")).unwrap(),
    );
    put(
        Input::Metrics,
        "metrics.csv",
        &std::fs::read(run.join("metrics.csv")).unwrap(),
    );
    let rec = run.join("recordings/stage1-ep2.mcap");
    put(Input::Mcap, "stage1-ep2.mcap", &std::fs::read(rec).unwrap());
    // A few real messages of each type, from the in-process pipeline.
    let cfg = marta_app::store::config::StageConfig::load(&repo("configs/stage1.toml")).unwrap();
    let memory = marta_cognition::memory::ProceduralMemory::new(cfg.stage, cfg.stage.actions());
    let mut agent =
        marta_app::hosting::agent::inproc_agent(&cfg, memory, marta_cognition::Mode::Train)
            .unwrap();
    let mut steps = 0;
    agent
        .run_episode(1, 7, |log, f, s| {
            if steps == 3 {
                let tagged = |kind: u8, bytes: &[u8]| [&[kind][..], bytes].concat();
                put(Input::Message, "frame", &tagged(0, bytemuck::bytes_of(f)));
                put(
                    Input::Message,
                    "salience",
                    &tagged(1, bytemuck::bytes_of(s)),
                );
                put(
                    Input::Message,
                    "steplog",
                    &tagged(3, bytemuck::bytes_of(log)),
                );
            }
            steps += 1;
        })
        .unwrap();
    let mut c = marta_runtime::Command::begin(1, 7);
    c.stamp_phase(1, 0, marta_runtime::Phase::Begin);
    put(
        Input::Message,
        "command",
        &[&[2u8][..], bytemuck::bytes_of(&c)].concat(),
    );
}

/// Regression (found by `cargo fuzz`): a metadata string whose length claims 2.3 GB
/// made the mcap crate ask for 2.3 GB at once (libFuzzer's malloc limit stopped
/// it). The reader checks every record's strings first: the file is refused with an
/// error naming it, and nothing near that size is asked for.
#[test]
fn a_recording_whose_metadata_string_claims_2_gb_is_an_error() {
    let p = repo("fuzz/corpus/mcap/regression-oom-metadata-string-length");
    let bytes = std::fs::read(&p).unwrap();
    let (refused, largest) = crate::hostile::largest_allocation(|| {
        match marta_record::Recording::from_bytes(bytes.clone(), &p) {
            Err(e) => e.to_string(),
            Ok(r) => marta_app::running::replay::summary(&r)
                .unwrap_err()
                .to_string(),
        }
    });
    assert!(refused.contains("regression-oom"), "{refused}");
    assert!(largest < 64 << 20, "the reader asked for {largest} bytes");
    assert!(!Input::Mcap.feed(&bytes));
}

/// Regression (found by `cargo fuzz`): an attachment index whose offset and length
/// wrap around made the mcap crate slice backwards and panic. It is an error.
#[test]
fn a_recording_whose_attachment_index_wraps_is_an_error_not_a_panic() {
    let p = repo("fuzz/corpus/mcap/regression-panic-attachment-index-wraps");
    let bytes = std::fs::read(&p).unwrap();
    assert!(!Input::Mcap.feed(&bytes));
    let refused = match marta_record::Recording::from_bytes(bytes, &p) {
        Err(e) => e.to_string(),
        Ok(r) => r.attachment("config.toml").unwrap_err().to_string(),
    };
    assert!(refused.contains("regression-panic"), "{refused}");
}

/// Regression (found by the random pass in CI): a record inside an lz4 chunk that
/// claims 2^50 bytes made the mcap crate reserve them before reading any, and the
/// process aborted. The reader bounds the claim first, so the file is an error.
#[test]
fn a_chunk_record_claiming_a_petabyte_is_an_error_not_an_abort() {
    let p = PathBuf::from("petabyte-record.mcap");
    let bytes = with_chunk_holding(&lz4_frame(&record_header(0x05, 1 << 50)));
    let rec = marta_record::Recording::from_bytes(bytes, &p).unwrap();
    let e = rec.messages().unwrap_err().to_string();
    assert!(
        e.contains("petabyte-record.mcap") && e.contains("damaged"),
        "{e}"
    );
}

fn record_header(opcode: u8, len: u64) -> Vec<u8> {
    [&[opcode][..], &len.to_le_bytes()].concat()
}

fn lz4_frame(content: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut enc = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
    enc.write_all(content).unwrap();
    let (out, r) = enc.finish();
    r.unwrap();
    out
}

/// A valid lz4 MCAP file whose one chunk is replaced, at the same length, by one
/// holding `compressed`: the summary still points at it, so only the chunk is bad.
fn with_chunk_holding(compressed: &[u8]) -> Vec<u8> {
    let mut file = std::io::Cursor::new(Vec::new());
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Lz4))
        .create(&mut file)
        .unwrap();
    let schema = w.add_schema("s", "protobuf", b"x").unwrap();
    let channel = w
        .add_channel(schema, "/t", "protobuf", &Default::default())
        .unwrap();
    // Varied bytes, so that the real chunk is longer than the replacement.
    let payload: Vec<u8> = (0..4096u32).map(|i| (i * 7919 % 251) as u8).collect();
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    w.write_to_known_channel(&header, &payload).unwrap();
    w.finish().unwrap();
    drop(w);
    let mut bytes = file.into_inner();
    let (at, len) = first_chunk(&bytes);
    let mut body = Vec::new();
    body.extend_from_slice(&0u64.to_le_bytes()); // message start time
    body.extend_from_slice(&0u64.to_le_bytes()); // message end time
    body.extend_from_slice(&(1u64 << 20).to_le_bytes()); // uncompressed size
    body.extend_from_slice(&0u32.to_le_bytes()); // no CRC
    body.extend_from_slice(&3u32.to_le_bytes());
    body.extend_from_slice(b"lz4");
    body.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    body.extend_from_slice(compressed);
    assert!(body.len() <= len, "the replacement must fit the chunk");
    body.resize(len, 0);
    bytes[at..at + len].copy_from_slice(&body);
    bytes
}

/// The body (offset, length) of the first top-level chunk record.
fn first_chunk(bytes: &[u8]) -> (usize, usize) {
    let mut at = 8;
    loop {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if bytes[at] == 0x06 {
            return (at + 9, len);
        }
        at += 9 + len;
    }
}
