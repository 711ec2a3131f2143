//! The architecture and performance pages stay maps, and the architecture page stays
//! true to the code; the Python page and stubs name the reward's terms. The rules, kept simple:
//!
//! - **Size**: `docs/architecture.md` is at most 12,000 bytes and
//!   `docs/performance.md` at most 15,000 bytes.
//! - **Code spans** of `docs/architecture.md` are the text between a pair of single
//!   backticks on one line, outside fenced blocks; a line outside a fence must hold an
//!   even number of backticks (a span opens and closes on its line).
//! - **Paths**: a span that begins with `crates/`, `tests/`, `configs/`, `docs/` or
//!   `fuzz/` is a path from the repository's root, and that file or folder exists.
//! - **Types**: a span that is a name, or lowercase module segments joined by `::` and
//!   then a name (`Frame`, `marta_sim::Image`), where the name begins with an
//!   uppercase letter, holds only letters and digits and at least one lowercase letter
//!   (so `GRAPH` is not one), is declared somewhere in a `.rs` file under
//!   `crates/*/src` as `struct Name`, `enum Name`, `trait Name` or `type Name`.
//!   Other spans (`node::run`, `Actor::codelets`, `metrics.csv`) are not checked.
//! - **Reward terms**: the Python stubs' `WorldTerms` and `RewardTerms` list the
//!   world's and the learner's terms of `marta_vocab::Term`, and `docs/python.md`
//!   names each.

use marta_e2e::repo;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The pages' limits, in bytes.
const ARCHITECTURE_MAX: u64 = 12_000;
const PERFORMANCE_MAX: u64 = 15_000;

/// Where a span names a repository path.
const PATH_PREFIXES: [&str; 5] = ["crates/", "tests/", "configs/", "docs/", "fuzz/"];

/// The words that declare a type.
const DECLARATIONS: [&str; 4] = ["struct", "enum", "trait", "type"];

fn read(rel: &str) -> String {
    let path = repo(rel);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The code spans of a page, each with its line number; a line with an odd number of
/// backticks is an error.
fn spans(page: &str) -> Result<Vec<(usize, String)>, String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for (i, line) in page.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let parts: Vec<&str> = line.split('`').collect();
        if parts.len().is_multiple_of(2) {
            return Err(format!(
                "line {}: a code span does not close on its line",
                i + 1
            ));
        }
        out.extend(
            parts
                .iter()
                .skip(1)
                .step_by(2)
                .map(|s| (i + 1, (*s).to_string())),
        );
    }
    Ok(out)
}

/// The type a span names, by the rule above, or `None`.
fn type_name(span: &str) -> Option<&str> {
    let mut segments: Vec<&str> = span.split("::").collect();
    let name = segments.pop()?;
    let module = |s: &&str| {
        !s.is_empty()
            && s.starts_with(|c: char| c.is_ascii_lowercase() || c == '_')
            && s.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
    };
    let is_name = name.starts_with(|c: char| c.is_ascii_uppercase())
        && name.chars().all(|c| c.is_ascii_alphanumeric())
        && name.chars().any(|c| c.is_ascii_lowercase());
    (segments.iter().all(module) && is_name).then_some(name)
}

/// Every `.rs` file under `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    for entry in entries {
        let path = entry.expect("a folder entry reads").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|x| x == "rs") {
            out.push(path);
        }
    }
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Every name declared by `struct`, `enum`, `trait` or `type` in `text`.
fn declared_in(text: &str, names: &mut BTreeSet<String>) {
    for word in DECLARATIONS {
        let mut rest = text;
        while let Some(at) = rest.find(word) {
            let before = rest[..at].chars().next_back();
            let after = &rest[at + word.len()..];
            rest = after;
            if before.is_some_and(is_ident) || !after.starts_with(' ') {
                continue;
            }
            let name: String = after
                .trim_start()
                .chars()
                .take_while(|&c| is_ident(c))
                .collect();
            if !name.is_empty() {
                names.insert(name);
            }
        }
    }
}

/// Every type declared under `crates/*/src`.
fn declared_types() -> BTreeSet<String> {
    let mut files = Vec::new();
    let crates = repo("crates");
    for entry in std::fs::read_dir(&crates).expect("crates/ reads") {
        let src = entry.expect("a folder entry reads").path().join("src");
        if src.is_dir() {
            rust_files(&src, &mut files);
        }
    }
    let mut names = BTreeSet::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        declared_in(&text, &mut names);
    }
    names
}

fn size(rel: &str) -> u64 {
    let path = repo(rel);
    std::fs::metadata(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .len()
}

#[test]
fn the_architecture_and_performance_pages_stay_short() {
    let arch = size("docs/architecture.md");
    let perf = size("docs/performance.md");
    assert!(
        arch <= ARCHITECTURE_MAX,
        "docs/architecture.md is {arch} bytes, over {ARCHITECTURE_MAX}"
    );
    assert!(
        perf <= PERFORMANCE_MAX,
        "docs/performance.md is {perf} bytes, over {PERFORMANCE_MAX}"
    );
}

#[test]
fn every_path_the_architecture_page_names_exists() {
    let page = read("docs/architecture.md");
    let spans = spans(&page).unwrap_or_else(|e| panic!("docs/architecture.md: {e}"));
    let missing: Vec<String> = spans
        .iter()
        .filter(|(_, s)| PATH_PREFIXES.iter().any(|p| s.starts_with(p)))
        .filter(|(_, s)| !repo(s).exists())
        .map(|(line, s)| format!("line {line}: `{s}`"))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/architecture.md names paths that do not exist:\n{}",
        missing.join("\n")
    );
}

#[test]
fn every_type_the_architecture_page_names_is_declared() {
    let page = read("docs/architecture.md");
    let spans = spans(&page).unwrap_or_else(|e| panic!("docs/architecture.md: {e}"));
    let declared = declared_types();
    let named: Vec<(usize, &str)> = spans
        .iter()
        .filter_map(|(line, s)| type_name(s).map(|n| (*line, n)))
        .collect();
    assert!(
        !named.is_empty(),
        "the page names no type: the rule reads nothing"
    );
    let missing: Vec<String> = named
        .iter()
        .filter(|(_, n)| !declared.contains(*n))
        .map(|(line, n)| format!("line {line}: `{n}`"))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/architecture.md names types declared nowhere under crates/*/src:\n{}",
        missing.join("\n")
    );
}

#[test]
fn the_rules_read_spans_as_documented() {
    assert_eq!(type_name("Frame"), Some("Frame"));
    assert_eq!(type_name("marta_sim::Image"), Some("Image"));
    assert_eq!(type_name("GRAPH"), None);
    assert_eq!(type_name("node::run"), None);
    assert_eq!(type_name("Actor::codelets"), None);
    assert_eq!(type_name("Phase::Begin"), None);
    assert_eq!(type_name("Slots<FrameSlot>"), None);
    let page = "a `crates/sim` and `Frame`\n```\n`ignored`\n```\n`x`";
    let got: Vec<String> = spans(page)
        .expect("the spans read")
        .into_iter()
        .map(|(_, s)| s)
        .collect();
    assert_eq!(got, ["crates/sim", "Frame", "x"]);
    assert!(spans("an `open span\nclosed`").is_err());
    let mut names = BTreeSet::new();
    declared_in(
        "pub struct A<T>;\nenum B {}\npub(crate) trait C {}\ntype D = u8;\nlet structure = 1;\nfn Estruct E() {}",
        &mut names,
    );
    assert_eq!(names, ["A", "B", "C", "D"].map(String::from).into());
}

/// The names in a stub's `class NAME(...):` block: its `key: type` lines.
fn stub_keys(stub: &str, class: &str) -> Vec<String> {
    let head = format!("class {class}(");
    stub.lines()
        .skip_while(|l| !l.starts_with(&head))
        .skip(1)
        .take_while(|l| l.is_empty() || l.starts_with(' '))
        .filter_map(|l| l.trim().split_once(": ").map(|(k, _)| k.to_string()))
        .filter(|k| k.chars().all(|c| c.is_ascii_lowercase() || c == '_'))
        .collect()
}

#[test]
fn the_python_stubs_and_page_name_the_reward_terms_as_they_are() {
    use marta_vocab::{Judge, Term};
    let stub = read("crates/py/python/marta/_core.pyi");
    let names = |j: Judge| j.terms().map(|t| t.name().to_string()).collect::<Vec<_>>();
    assert_eq!(stub_keys(&stub, "WorldTerms"), names(Judge::World));
    assert_eq!(stub_keys(&stub, "RewardTerms"), names(Judge::Learner));
    let page = read("docs/python.md");
    for t in Term::ALL {
        assert!(page.contains(&format!("`{}`", t.name())), "{}", t.name());
    }
}
