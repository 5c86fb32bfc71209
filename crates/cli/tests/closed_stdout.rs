//! A closed stdout does not lose a run: `slung eval … --json FILE | head -1` still writes FILE
//! and exits 0, where a `println!` would panic on the broken pipe after the first line.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn eval_with_a_closed_stdout_writes_its_json_and_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("eval.json");
    let mut child = Command::new(env!("CARGO_BIN_EXE_slung"))
        .current_dir(root())
        .args(["--quiet", "eval", "--policy", "policies/hover1.onnx"])
        .args(["--episodes", "3", "--threads", "1", "--json"])
        .arg(&json)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end before the first line is written (what `head -1` does after it).
    drop(child.stdout.take());
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "exit {status}; stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 3, "{summary}");
}
