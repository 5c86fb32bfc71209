//! Shipped policies evaluate exactly as recorded: `slung eval` on seeds 0 and 1 reproduces the
//! JSON summaries in `tests/golden/` field for field and bit for bit (floats are written as
//! shortest round-trip decimals, so equal text means equal `f64`).
//!
//! A field added to the summary later does not break this test (the golden files are a subset
//! contract: every field they hold must be present with the same value). A policy replaced on
//! purpose needs its golden files rewritten with the command in the failure message.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every field of `want` is in `got` with the same value; arrays have the same length.
fn contains(want: &Value, got: &Value, path: &str, diffs: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(w), Value::Object(g)) => {
            for (k, wv) in w {
                match g.get(k) {
                    Some(gv) => contains(wv, gv, &format!("{path}.{k}"), diffs),
                    None => diffs.push(format!("{path}.{k}: missing")),
                }
            }
        }
        (Value::Array(w), Value::Array(g)) if w.len() == g.len() => {
            for (i, (wv, gv)) in w.iter().zip(g).enumerate() {
                contains(wv, gv, &format!("{path}[{i}]"), diffs);
            }
        }
        _ if want == got => {}
        _ => diffs.push(format!("{path}: want {want}, got {got}")),
    }
}

fn check(policy: &str, seed: u64) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval.json");
    let policy_arg = format!("policies/{policy}.onnx");
    let status = Command::new(env!("CARGO_BIN_EXE_slung"))
        .current_dir(root())
        .args(["eval", "--policy", &policy_arg, "--seed", &seed.to_string()])
        .args(["--threads", "1", "--json"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "slung eval failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let got: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let golden = root().join(format!("crates/cli/tests/golden/{policy}-s{seed}.json"));
    let want: Value = serde_json::from_str(&std::fs::read_to_string(&golden).unwrap()).unwrap();
    let mut diffs = Vec::new();
    contains(&want, &got, "", &mut diffs);
    assert!(
        diffs.is_empty(),
        "{policy} seed {seed} no longer evaluates as recorded in {} ({} differences, first: {:?}); \
         if the policy was replaced on purpose, rewrite it with \
         `slung eval --policy {policy_arg} --seed {seed} --threads 1 --json {}`",
        golden.display(),
        diffs.len(),
        &diffs[..diffs.len().min(5)],
        golden.display()
    );
}

#[test]
fn hover1_evaluates_as_recorded() {
    check("hover1", 0);
    check("hover1", 1);
}

#[test]
fn hover3_evaluates_as_recorded() {
    check("hover3", 0);
    check("hover3", 1);
}

#[test]
fn race1_evaluates_as_recorded() {
    check("race1", 0);
    check("race1", 1);
}

#[test]
fn race3_evaluates_as_recorded() {
    check("race3", 0);
    check("race3", 1);
}
