//! The embedding examples fly. hover1: from three starts within its training range the payload
//! ends within 0.1 m of the goal after 8 s. The tutorial's waypoint policy, with the observation
//! and the passages written by hand: it keeps passing the waypoints in order for 32 s, as
//! `slung eval` saw it do (12 laps, first lap 2.46 s). A missing policy file is an error that
//! names it.

use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(args: &[&str]) -> std::process::Output {
    run_bin(env!("CARGO_BIN_EXE_embed-hover1"), args)
}

fn run_bin(bin: &str, args: &[&str]) -> std::process::Output {
    Command::new(bin).args(args).current_dir(repo()).output().expect("the example runs")
}

/// The text after `"key": ` up to the next `,` at depth 0 (a number or a flat list).
fn field(stdout: &[u8], key: &str) -> String {
    let text = String::from_utf8_lossy(stdout);
    let key = format!("\"{key}\": ");
    let at = text.find(&key).unwrap_or_else(|| panic!("no {key} in {text}")) + key.len();
    let rest = &text[at..];
    let end =
        if rest.starts_with('[') { rest.find(']').unwrap() + 1 } else { rest.find([',', '}']).unwrap() };
    rest[..end].to_string()
}

fn final_error(stdout: &[u8]) -> f64 {
    field(stdout, "final_error_m").parse().expect("a number")
}

fn list(text: &str) -> Vec<f64> {
    text.trim_matches(['[', ']'])
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().unwrap())
        .collect()
}

#[test]
fn shipped_hover1_reaches_the_goal_from_three_starts() {
    for start in [["1.0", "-1.0", "4.0"], ["-1.5", "0.5", "6.0"], ["0.0", "1.2", "3.8"]] {
        let out = run(&["policies/hover1.onnx", start[0], start[1], start[2]]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let e = final_error(&out.stdout);
        assert!(e < 0.1, "start {start:?}: final error {e} m");
    }
}

#[test]
fn tutorial_waypoint_policy_keeps_passing_the_waypoints_in_order() {
    let out = run_bin(env!("CARGO_BIN_EXE_embed-waypoints"), &["examples/waypoints/policy.onnx"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let passages: usize = field(&out.stdout, "passages").parse().unwrap();
    let laps = list(&field(&out.stdout, "lap_ends_s"));
    assert!(passages >= 40, "only {passages} waypoint passages in 32 s");
    assert!(laps[0] < 3.0, "first lap (all four waypoints from rest) took {} s", laps[0]);
    let end = list(&field(&out.stdout, "final_payload_m"));
    assert!(end.iter().all(|x| x.abs() < 8.0) && end[2] > 0.0, "payload left the arena: {end:?}");
}

#[test]
fn a_missing_policy_is_an_error_naming_the_file() {
    let out = run(&["policies/no-such-policy.onnx"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no-such-policy.onnx"), "{err}");
}
