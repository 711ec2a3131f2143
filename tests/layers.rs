//! The layering of every crate, read from its source:
//!
//! - **Crates**: every folder of `crates/` has its place in [`CRATES`], the order of the
//!   architecture page's table (lowest first), and a crate's code names (`marta_sim::`,
//!   `use marta_vocab`) only crates of a lower place: never one above it, nor one beside
//!   it (sim, attention and cognition never name each other).
//! - **Folders**: in a crate with layered folders ([`FOLDER_LAYERS`]: the app
//!   crate's `store`, `hosting`, `running`, `presenting` and `commands`, lowest first),
//!   every module sits in one of them and imports only from its own layer and those
//!   below it.
//! - **Size**: no source file under any `crates/*/src` is longer than 600 lines.
//!
//! Comment lines are not read (doc comments name other layers and crates).

#![allow(clippy::unwrap_used)]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The crates of `crates/` by place, lowest first; a crate names only crates of a
/// lower place.
const CRATES: [&[&str]; 8] = [
    &["hack"],
    &["vocab"],
    &["runtime"],
    &["sim", "attention", "cognition"],
    &["record"],
    &["app"],
    &["cli"],
    &["py"],
];

/// The crates whose top folders of `src` are layers, with the layers lowest first.
const FOLDER_LAYERS: [(&str, &[&str]); 1] = [(
    "app",
    &["store", "hosting", "running", "presenting", "commands"],
)];

/// The longest a source file may be, in lines.
const MAX_LINES: usize = 600;

/// Every `.rs` file under `dir`, sorted.
fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The folders of `crates/`, sorted.
fn crate_folders() -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_dir(marta_e2e::repo("crates"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    out.sort();
    out
}

/// The `src` folder of crate `name`.
fn src_of(name: &str) -> PathBuf {
    marta_e2e::repo(&format!("crates/{name}/src"))
}

/// The place of crate `name` in [`CRATES`].
fn place(name: &str) -> Option<usize> {
    CRATES.iter().position(|row| row.contains(&name))
}

/// The code of a file without its comments' lines.
fn code(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Every place in `text` where `needle` stands as a whole word at its end (and, with
/// `word_start`, at its start too).
fn occurrences(text: &str, needle: &str, word_start: bool) -> usize {
    let mut found = 0;
    let mut at = 0;
    while let Some(i) = text[at..].find(needle) {
        let start = at + i;
        let end = start + needle.len();
        let starts = !word_start || !text[..start].chars().next_back().is_some_and(is_ident);
        let ends = !text[end..].chars().next().is_some_and(is_ident);
        if starts && ends {
            found += 1;
        }
        at = end;
    }
    found
}

/// The layers of `layers` that `text` names in a path (`crate::running`,
/// `super::presenting`), by index.
fn named_layers(text: &str, layers: &[&str]) -> Vec<usize> {
    let mut found = Vec::new();
    for (k, layer) in layers.iter().enumerate() {
        for prefix in ["crate::", "super::"] {
            let n = occurrences(text, &format!("{prefix}{layer}"), false);
            found.extend(std::iter::repeat_n(k, n));
        }
    }
    found
}

/// The crates of [`CRATES`] that `text` names (`marta_sim`, as a whole word).
fn named_crates(text: &str) -> BTreeSet<&'static str> {
    CRATES
        .iter()
        .flat_map(|row| row.iter().copied())
        .filter(|name| occurrences(text, &format!("marta_{name}"), true) > 0)
        .collect()
}

#[test]
fn every_crate_has_a_place_in_the_crate_order() {
    let folders = crate_folders();
    let listed: BTreeSet<&str> = CRATES.iter().flat_map(|row| row.iter().copied()).collect();
    let unplaced: Vec<&String> = folders
        .iter()
        .filter(|f| !listed.contains(f.as_str()))
        .collect();
    assert!(
        unplaced.is_empty(),
        "crates without a place in CRATES: {unplaced:?}"
    );
    let gone: Vec<&&str> = listed
        .iter()
        .filter(|c| !folders.iter().any(|f| f == *c))
        .collect();
    assert!(
        gone.is_empty(),
        "CRATES names crates not in crates/: {gone:?}"
    );
    for name in &folders {
        assert!(src_of(name).is_dir(), "crates/{name} has no src folder");
    }
}

#[test]
fn no_crate_names_a_crate_above_or_beside_it() {
    let mut wrong = Vec::new();
    for name in crate_folders() {
        let Some(own) = place(&name) else { continue };
        let src = src_of(&name);
        for file in sources(&src) {
            for other in named_crates(&code(&file)) {
                if other != name && place(other).is_none_or(|p| p >= own) {
                    wrong.push(format!(
                        "crates/{name}/src/{}: names marta_{other}, not below {name}",
                        file.strip_prefix(&src).unwrap().display()
                    ));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn no_module_imports_from_a_higher_layer() {
    let mut wrong = Vec::new();
    for (name, layers) in FOLDER_LAYERS {
        let src = src_of(name);
        for file in sources(&src) {
            let rel = file.strip_prefix(&src).unwrap();
            let top = rel
                .components()
                .next()
                .unwrap()
                .as_os_str()
                .to_string_lossy();
            if rel == Path::new("lib.rs") {
                continue;
            }
            let Some(layer) = layers.iter().position(|l| *l == top) else {
                wrong.push(format!("crates/{name}/src/{}: in no layer", rel.display()));
                continue;
            };
            for k in named_layers(&code(&file), layers) {
                if k > layer {
                    wrong.push(format!(
                        "crates/{name}/src/{}: a {} module imports from {}",
                        rel.display(),
                        layers[layer],
                        layers[k]
                    ));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_checks_see_an_import_from_above() {
    let layers = FOLDER_LAYERS[0].1;
    assert_eq!(named_layers("use crate::presenting::viz;", layers), vec![3]);
    assert_eq!(named_layers("use crate::store::run;", layers), vec![0]);
    assert!(named_layers("use crate::storeroom::x;", layers).is_empty());
    assert_eq!(
        named_crates("use marta_sim::World;\nlet x = marta_vocab::Stage::One;"),
        ["sim", "vocab"].into()
    );
    assert!(named_crates("let marta_simulation = 1; my_marta_sim(); marta_version").is_empty());
    assert!(place("sim") < place("record"));
    assert_eq!(place("sim"), place("cognition"));
}

#[test]
fn no_source_file_is_longer_than_600_lines() {
    let mut long = Vec::new();
    let mut read = 0;
    for name in crate_folders() {
        for file in sources(&src_of(&name)) {
            read += 1;
            let lines = std::fs::read_to_string(&file).unwrap().lines().count();
            if lines > MAX_LINES {
                let rel = file.strip_prefix(marta_e2e::repo("")).unwrap_or(&file);
                long.push(format!("{}: {lines} lines", rel.display()));
            }
        }
    }
    assert!(read > 0, "no source file was read: the rule reads nothing");
    assert!(long.is_empty(), "{}", long.join("\n"));
}
