//! The crate graph's rules, read from `cargo metadata`: the domain crates never depend
//! on each other, only `runtime` (with its `ipc` feature) knows iceoryx2, only
//! `record` knows foxglove, mcap and prost, and no library depends on the command
//! line or the Python module.

#![allow(clippy::unwrap_used)]

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};

/// `cargo metadata` of the workspace.
fn metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(marta_e2e::repo(""))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Every workspace package's normal (non-dev) dependencies, by name.
fn graph() -> BTreeMap<String, Vec<(String, bool)>> {
    let v = metadata();
    let mut g = BTreeMap::new();
    for p in v["packages"].as_array().unwrap() {
        let deps = p["dependencies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| d["kind"].is_null())
            .map(|d| {
                (
                    d["name"].as_str().unwrap().to_string(),
                    d["optional"].as_bool().unwrap(),
                )
            })
            .collect();
        g.insert(p["name"].as_str().unwrap().to_string(), deps);
    }
    g
}

fn deps(g: &BTreeMap<String, Vec<(String, bool)>>, p: &str) -> BTreeSet<String> {
    g[p].iter().map(|(n, _)| n.clone()).collect()
}

#[test]
fn sim_attention_and_cognition_never_depend_on_each_other() {
    let g = graph();
    let domain = ["marta-sim", "marta-attention", "marta-cognition"];
    for a in domain {
        for b in domain {
            assert!(!deps(&g, a).contains(b), "{a} depends on {b}");
        }
    }
}

#[test]
fn only_runtime_depends_on_iceoryx2_and_only_through_its_ipc_feature() {
    let g = graph();
    for (p, ds) in &g {
        for (d, optional) in ds {
            if d.starts_with("iceoryx2") {
                assert_eq!(p, "marta-runtime", "{p} depends on {d}");
                assert!(optional, "runtime's iceoryx2 is not behind a feature");
            }
        }
    }
    let v = metadata();
    let runtime = v["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "marta-runtime")
        .unwrap();
    let ipc: Vec<&str> = runtime["features"]["ipc"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(ipc.contains(&"dep:iceoryx2"), "{ipc:?}");
}

#[test]
fn no_library_depends_on_the_cli_or_the_python_module() {
    let g = graph();
    for (p, ds) in &g {
        for (d, _) in ds {
            // The Python module embeds the command line, so that `python -m marta`
            // is the same program; it is a front end, not a library.
            let front_end_embeds_cli = p == "marta-py" && d == "marta-cli";
            assert!(
                front_end_embeds_cli || (d != "marta-cli" && d != "marta-py"),
                "{p} depends on {d}"
            );
        }
    }
    assert!(!deps(&g, "marta-cli").contains("marta-py"));
}

#[test]
fn the_vocabulary_depends_on_no_marta_crate() {
    let g = graph();
    // marta-hack holds no code: it only fixes the dependencies' features.
    assert!(
        deps(&g, "marta-vocab")
            .iter()
            .all(|d| !d.starts_with("marta-") || d == "marta-hack")
    );
}

#[test]
fn every_workspace_crate_shares_the_hack_crates_features() {
    let g = graph();
    for (p, ds) in g.iter().filter(|(p, _)| *p != "marta-hack") {
        assert!(
            ds.iter().any(|(d, _)| d == "marta-hack"),
            "{p} lacks marta-hack, so its build compiles dependencies a second time"
        );
    }
}

#[test]
fn only_record_depends_on_foxglove_mcap_and_prost() {
    let g = graph();
    // The end-to-end suite reads recordings with the mcap crate, as a user would.
    for (p, ds) in g.iter().filter(|(p, _)| *p != "marta-e2e") {
        for (d, _) in ds {
            if ["foxglove", "mcap", "prost"].contains(&d.as_str()) {
                assert_eq!(p, "marta-record", "{p} depends on {d}");
            }
        }
    }
    assert!(deps(&g, "marta-record").contains("foxglove"));
}
