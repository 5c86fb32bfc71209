//! The embedding example flies: from three starts within hover1's training range the payload
//! ends within 0.1 m of the goal after 8 s, and a missing policy file is an error that names it.

use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_embed-hover1"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("the example runs")
}

fn final_error(stdout: &[u8]) -> f64 {
    let text = String::from_utf8_lossy(stdout);
    let key = "\"final_error_m\": ";
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("no final error in {text}"))
        + key.len();
    let end = text[at..].find(',').expect("JSON continues") + at;
    text[at..end].parse().expect("a number")
}

#[test]
fn shipped_hover1_reaches_the_goal_from_three_starts() {
    for start in [
        ["1.0", "-1.0", "4.0"],
        ["-1.5", "0.5", "6.0"],
        ["0.0", "1.2", "3.8"],
    ] {
        let out = run(&["policies/hover1.onnx", start[0], start[1], start[2]]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let e = final_error(&out.stdout);
        assert!(e < 0.1, "start {start:?}: final error {e} m");
    }
}

#[test]
fn a_missing_policy_is_an_error_naming_the_file() {
    let out = run(&["policies/no-such-policy.onnx"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no-such-policy.onnx"), "{err}");
}
