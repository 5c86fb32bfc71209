//! `slung sim`: the scenario contract (schema, errors naming fields, output layout).

use std::path::PathBuf;
use std::process::Command;

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_slung"))
}

const BASE: &str = include_str!("../../../examples/hover1_static.json");

fn run_text(text: &str, extra: &[&str]) -> (bool, String, String) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.json");
    std::fs::write(&p, text).unwrap();
    let out = Command::new(bin())
        .arg("sim")
        .arg(&p)
        .args(extra)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn static_hover_stays_put_and_output_has_the_documented_layout() {
    let (ok, stdout, stderr) = run_text(BASE, &[]);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!((v["time"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    let p = &v["state"]["payload"]["position"];
    for k in 0..3 {
        assert!(p[k].as_f64().unwrap().abs() < 1e-9);
    }
    assert_eq!(v["state"]["links"].as_array().unwrap().len(), 1);
    assert_eq!(
        v["state"]["quads"][0]["attitude"].as_array().unwrap().len(),
        4
    );
    let q = &v["quads"][0]["position"];
    assert!(
        (q[2].as_f64().unwrap() - 1.0).abs() < 1e-9,
        "quad 1 m above the payload"
    );
    // E = m1 g l (payload at z = 0, quad at z = 1).
    assert!((v["energy"].as_f64().unwrap() - 0.752 * 9.81).abs() < 1e-9);
}

#[test]
fn presets_rates_and_csv_work() {
    let text = BASE
        .replace(
            r#""system": {
    "gravity": 9.81,
    "payload": {"mass": 0.5, "inertia": [0.0025, 0.0021, 0.0043]},
    "quads": [{"mass": 0.752, "inertia": [0.0025, 0.0021, 0.0043],
               "link_length": 1.0, "attachment": [0.0, 0.0, 0.0]}]
  }"#,
            r#""system": {"preset": "hover1"}"#,
        )
        .replace(
            r#"{"wrench": {"thrust": [12.28212], "moment": [[0, 0, 0]]}}"#,
            r#"{"rates": {"thrust": [12.28212], "body_rates": [[0, 0, 1]]}}"#,
        )
        .replace(r#""duration": 1.0"#, r#""duration": 0.1"#);
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let (ok, stdout, stderr) = run_text(&text, &["--out", csv.to_str().unwrap(), "--every", "100"]);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let w = v["state"]["quads"][0]["angular_velocity"][2]
        .as_f64()
        .unwrap();
    assert!(
        w > 0.5 && w < 1.0,
        "yaw rate rising toward the 1 rad/s command: {w}"
    );
    let body = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = body.lines().collect();
    assert!(lines[0].starts_with("t,x0,y0,z0"));
    assert_eq!(lines.len(), 1 + 11, "header + t=0 + 10 rows");
}

#[test]
fn malformed_scenarios_are_refused_naming_the_field() {
    let cases: &[(&str, &str, &str)] = &[
        (
            r#""duration": 1.0"#,
            r#""duration": 1.0, "colour": 1"#,
            "colour",
        ),
        (
            r#""position": [0, 0, 0]"#,
            r#""position": [0, 0]"#,
            "state.payload.position",
        ),
        (
            r#""thrust": [12.28212]"#,
            r#""thrust": [12.28212, 1.0]"#,
            "input.wrench.thrust",
        ),
        (
            r#""attitude": [1, 0, 0, 0], "angular_velocity": [0, 0, 0]}]"#,
            r#""attitude": [1.01, 0, 0, 0], "angular_velocity": [0, 0, 0]}]"#,
            "quads[0].attitude",
        ),
        (r#""mass": 0.752"#, r#""mass": -0.752"#, "quads[0].mass"),
        (
            r#""inertia": [0.0025, 0.0021, 0.0043]}"#,
            r#""inertia": [0.0025, 0.0021]}"#,
            "system.payload.inertia",
        ),
        (r#""dt": 0.0001"#, r#""dt": 0"#, "dt"),
        (
            r#""integrator": "rk4""#,
            r#""integrator": "rk5""#,
            "integrator",
        ),
    ];
    for (from, to, field) in cases {
        assert!(BASE.contains(from), "test case does not apply: {from}");
        let (ok, stdout, stderr) = run_text(&BASE.replacen(from, to, 1), &[]);
        assert!(!ok, "accepted a bad scenario ({field})");
        assert!(stdout.is_empty(), "partial output on stdout: {stdout}");
        assert!(
            stderr.contains(field),
            "error for {field} does not name it: {stderr}"
        );
    }
}

#[test]
fn links_and_state_count_must_match_quads() {
    let text = BASE.replace(
        r#""links": [{"direction": [0, 0, -1], "angular_velocity": [0, 0, 0]}]"#,
        r#""links": [{"direction": [0, 0, -1], "angular_velocity": [0, 0, 0]}, {"direction": [0, 0, -1], "angular_velocity": [0, 0, 0]}]"#,
    );
    let (ok, _, stderr) = run_text(&text, &[]);
    assert!(!ok && stderr.contains("links"), "{stderr}");
}
