//! The sections that the reward's term table (`marta_vocab::Term`, `marta_vocab::Part`)
//! writes outside Rust, between a `begin` and an `end` marker line: the recording
//! schema's term fields (`crates/record/proto/marta.proto`) and the Python stubs' term
//! dicts (`crates/py/python/marta/_core.pyi`). Each committed section must equal what
//! the table gives; `MARTA_BLESS=1 cargo test -p marta-vocab --test generated` rewrites
//! them after a change to the table, so that no one edits them by hand.
//!
//! Field numbers: a term's field in `RewardTerms` is its place in the table, from 1; an
//! episode column's field in `AgentEpisode` keeps the number it had when the table took
//! over the schema ([`FROZEN_COLUMNS`]), and a column added later is numbered
//! [`NEW_COLUMNS`] plus its place among the columns. The table only grows at its end,
//! so no number ever moves, and old recordings still read.

use marta_vocab::{Judge, Part, Term};
use std::path::PathBuf;

/// A path from the repository's root.
fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel)
}

/// The episode columns' field numbers before the table took over the schema.
const FROZEN_COLUMNS: [(&str, u32); 8] = [
    ("r_new_row", 12),
    ("r_motor", 13),
    ("r_virtual", 14),
    ("r_top_down", 15),
    ("r_curiosity", 16),
    ("r_penalty", 17),
    ("r_bonus", 22),
    ("r_reacquire", 23),
];

/// Where the field numbers of later columns start.
const NEW_COLUMNS: u32 = 100;

/// The marker lines' text, after the comment sign.
const BEGIN: &str = "generated from the term table (crates/vocab/tests/generated.rs): begin";
const END: &str = "generated from the term table: end";

/// One generated section: the file, the line after which it stands (the section's
/// anchor, unique in the file), its comment sign and indent, and its lines.
struct Section {
    file: &'static str,
    anchor: &'static str,
    comment: &'static str,
    indent: &'static str,
    lines: Vec<String>,
}

fn reward_terms() -> Vec<String> {
    Term::ALL
        .iter()
        .map(|t| format!("float {} = {};", t.name(), t.index() + 1))
        .collect()
}

fn episode_columns() -> Vec<String> {
    Part::ALL
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let frozen = FROZEN_COLUMNS.iter().find(|(c, _)| *c == p.column());
            let number = frozen.map_or(NEW_COLUMNS + i as u32, |(_, n)| *n);
            format!("float {} = {number};", p.column())
        })
        .collect()
}

fn typed_dict(judge: Judge) -> Vec<String> {
    judge
        .terms()
        .map(|t| format!("{}: float  # {}", t.name(), t.doc()))
        .collect()
}

fn sections() -> Vec<Section> {
    let proto = |anchor, lines| Section {
        file: "crates/record/proto/marta.proto",
        anchor,
        comment: "//",
        indent: "  ",
        lines,
    };
    let stub = |anchor, lines| Section {
        file: "crates/py/python/marta/_core.pyi",
        anchor,
        comment: "#",
        indent: "    ",
        lines,
    };
    vec![
        proto("message RewardTerms {", reward_terms()),
        proto("message AgentEpisode {", episode_columns()),
        stub("class WorldTerms(TypedDict):", typed_dict(Judge::World)),
        stub("class RewardTerms(WorldTerms):", typed_dict(Judge::Learner)),
    ]
}

/// `text` with `s`'s section (the first after its anchor, before the anchor's closing
/// line) made to hold `s.lines`; an error when the anchor or its markers are missing.
fn rewrite(text: &str, s: &Section) -> Result<String, String> {
    let begin = format!("{}{} {BEGIN}", s.indent, s.comment);
    let end = format!("{}{} {END}", s.indent, s.comment);
    let at = text
        .find(&format!("{}\n", s.anchor))
        .ok_or_else(|| format!("{}: no line `{}`", s.file, s.anchor))?;
    // The section ends at the first line that closes the anchor's block: a `}` or a
    // line that is not indented.
    let block_end = text[at..]
        .split_inclusive('\n')
        .skip(1)
        .scan(at + s.anchor.len() + 1, |pos, line| {
            let start = *pos;
            *pos += line.len();
            Some((start, line))
        })
        .find(|(_, l)| l.starts_with('}') || !(l.starts_with(' ') || l.trim().is_empty()))
        .map_or(text.len(), |(start, _)| start);
    let within = &text[at..block_end];
    let from = at
        + within
            .find(&format!("{begin}\n"))
            .ok_or_else(|| format!("{}: no begin marker after `{}`", s.file, s.anchor))?;
    let body = from + begin.len() + 1;
    let to = body
        + text[body..block_end]
            .find(&format!("{end}\n"))
            .ok_or_else(|| format!("{}: no end marker after `{}`", s.file, s.anchor))?;
    let lines: String = s
        .lines
        .iter()
        .map(|l| format!("{}{l}\n", s.indent))
        .collect();
    Ok(format!("{}{lines}{}", &text[..body], &text[to..]))
}

#[test]
fn the_schema_and_the_stubs_hold_the_term_table_as_it_is() {
    let bless = std::env::var_os("MARTA_BLESS").is_some();
    let mut stale = Vec::new();
    let mut files: Vec<&str> = sections().iter().map(|s| s.file).collect();
    files.dedup();
    for file in files {
        let path = repo(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let mut new = text.clone();
        for s in sections().iter().filter(|s| s.file == file) {
            new = rewrite(&new, s).unwrap();
        }
        if new == text {
            continue;
        }
        if bless {
            let tmp = path.with_extension("blessing");
            std::fs::write(&tmp, &new).unwrap();
            std::fs::rename(&tmp, &path).unwrap();
        } else {
            stale.push(file);
        }
    }
    assert!(
        stale.is_empty(),
        "{stale:?} do not hold the term table: run MARTA_BLESS=1 cargo test -p marta-vocab --test generated"
    );
}

#[test]
fn a_column_keeps_its_field_number_and_a_new_one_is_numbered_after_the_frozen_ones() {
    let columns = episode_columns();
    assert_eq!(columns[0], "float r_new_row = 12;");
    assert!(columns.contains(&"float r_reacquire = 23;".to_string()));
    assert_eq!(columns.len(), Part::COUNT);
    // Every part has a frozen number; the next one's is its place after 100.
    for p in Part::ALL {
        assert!(FROZEN_COLUMNS.iter().any(|(c, _)| *c == p.column()));
    }
    let s = Section {
        file: "x",
        anchor: "message A {",
        comment: "//",
        indent: "  ",
        lines: vec!["float a = 1;".into()],
    };
    let text =
        format!("message A {{\n  uint32 b = 2;\n  // {BEGIN}\n  float old = 1;\n  // {END}\n}}\n");
    let want =
        format!("message A {{\n  uint32 b = 2;\n  // {BEGIN}\n  float a = 1;\n  // {END}\n}}\n");
    assert_eq!(rewrite(&text, &s).unwrap(), want);
    assert!(rewrite("message B {\n}\n", &s).is_err());
    // A section whose markers are missing never takes the next block's.
    let next = format!("message A {{\n}}\nmessage C {{\n  // {BEGIN}\n  // {END}\n}}\n");
    assert!(rewrite(&next, &s).is_err());
}
