//! Config files, structure-aware: a TOML table of sections and keys drawn from the
//! real ones, with values of every TOML type, besides raw bytes.
#![no_main]

use arbitrary::Arbitrary;
use marta_app::running::inputs::Input;

const SECTIONS: [&str; 10] = [
    "", "world", "world.blocks", "world.pioneer", "world.marta", "physics", "camera",
    "attention", "cognition", "record",
];
const KEYS: [&str; 16] = [
    "stage", "width", "height", "fov_deg", "episodes", "seed", "alpha", "gamma",
    "curiosity_mode", "goals", "limits", "compression", "chunk_size", "channels",
    "experiment", "variant",
];

#[derive(Debug, Arbitrary)]
enum Value {
    Int(i64),
    Float(f64),
    Bool(bool),
    Text(String),
    List(Vec<i32>),
}

#[derive(Debug, Arbitrary)]
struct Entry {
    section: u8,
    key: u8,
    value: Value,
}

#[derive(Debug, Arbitrary)]
enum Config {
    Raw(Vec<u8>),
    Table(Vec<Entry>),
}

libfuzzer_sys::fuzz_target!(|c: Config| {
    let text = match c {
        Config::Raw(bytes) => {
            Input::Config.feed(&bytes);
            return;
        }
        Config::Table(entries) => entries
            .iter()
            .map(|e| {
                let section = SECTIONS[e.section as usize % SECTIONS.len()];
                let key = KEYS[e.key as usize % KEYS.len()];
                let value = match &e.value {
                    Value::Int(v) => v.to_string(),
                    Value::Float(v) => format!("{v:?}"),
                    Value::Bool(v) => v.to_string(),
                    Value::Text(v) => format!("{v:?}"),
                    Value::List(v) => format!("{v:?}"),
                };
                let head = if section.is_empty() { String::new() } else { format!("[{section}]\n") };
                format!("{head}{key} = {value}\n")
            })
            .collect::<String>(),
    };
    Input::Config.feed(text.as_bytes());
});
