//! The experiments crate's layers, read from its source: every module sits in one of
//! `store`, `hosting`, `running`, `presenting` and `commands` (lowest first), and a
//! module imports only from its own layer and those below it. No source file of the
//! experiments crate or of the command line is longer than 600 lines.

#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

/// The layers, lowest first.
const LAYERS: [&str; 5] = ["store", "hosting", "running", "presenting", "commands"];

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

/// The code of a file without its comments' lines (doc comments name other layers).
fn code(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The layers `text` names in a path (`crate::running`, `super::presenting`).
fn named_layers(text: &str) -> Vec<usize> {
    let mut found = Vec::new();
    for (k, layer) in LAYERS.iter().enumerate() {
        for prefix in ["crate::", "super::"] {
            let needle = format!("{prefix}{layer}");
            let mut at = 0;
            while let Some(i) = text[at..].find(&needle) {
                let end = at + i + needle.len();
                let whole = !text[end..]
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_alphanumeric() || c == '_');
                if whole {
                    found.push(k);
                }
                at = end;
            }
        }
    }
    found
}

#[test]
fn no_module_imports_from_a_higher_layer() {
    let src = marta_e2e::repo("crates/experiments/src");
    let mut wrong = Vec::new();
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
        let Some(layer) = LAYERS.iter().position(|l| *l == top) else {
            wrong.push(format!("{}: in no layer", rel.display()));
            continue;
        };
        for k in named_layers(&code(&file)) {
            if k > layer {
                wrong.push(format!(
                    "{}: a {} module imports from {}",
                    rel.display(),
                    LAYERS[layer],
                    LAYERS[k]
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_check_sees_an_import_from_above() {
    assert_eq!(named_layers("use crate::presenting::viz;"), vec![3]);
    assert_eq!(named_layers("use crate::store::run;"), vec![0]);
    assert!(named_layers("use crate::storeroom::x;").is_empty());
}

#[test]
fn no_source_file_is_longer_than_600_lines() {
    let mut long = Vec::new();
    for dir in ["crates/experiments/src", "crates/cli/src"] {
        for file in sources(&marta_e2e::repo(dir)) {
            let lines = std::fs::read_to_string(&file).unwrap().lines().count();
            if lines > MAX_LINES {
                long.push(format!("{}: {lines} lines", file.display()));
            }
        }
    }
    assert!(long.is_empty(), "{}", long.join("\n"));
}
