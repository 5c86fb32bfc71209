//! The physics figures of `slung eval`'s JSON (a contract: `docs/report.md`): link tension,
//! the pushing fraction, payload acceleration, and for race the payload's margin to the gate
//! frames at its passages, overall and per gate; `--report` draws the margins per gate.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn eval(policy: &str, extra: &[&str]) -> (Value, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval.json");
    let run = Command::new(env!("CARGO_BIN_EXE_slung"))
        .current_dir(root())
        .args([
            "-q",
            "eval",
            "--policy",
            policy,
            "--episodes",
            "8",
            "--seed",
            "5",
        ])
        .args(["--json"])
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("link tension p50"), "{stdout}");
    let v = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    (v, dir)
}

fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64().unwrap_or_else(|| panic!("{path:?}: {x}"))
}

/// race1 flies on a taut link (seed's single quad, 0.3 m): tensions are positive and of the
/// order of the payload's weight, the link never pushes, the payload's acceleration is a few
/// g; every passage clears the frame and the per-gate figures cover the seven gates; its
/// first-lap median is read against the full-model bound beside the built-in task.
#[test]
fn race1_reports_a_taut_link_and_its_gate_margins() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r");
    let (v, _d) = eval(
        "policies/race1.onnx",
        &["--report", report.to_str().unwrap()],
    );
    // One tension a step of each episode (no crash: every step also gives an acceleration).
    assert_eq!(f(&v, &["crashes"]), 0.0);
    let steps = f(&v, &["payload_accel_mps2", "count"]);
    assert_eq!(f(&v, &["link_tension_n", "count"]), steps);
    assert_eq!(steps % 8.0, 0.0);
    assert_eq!(f(&v, &["compressed_fraction"]), 0.0);
    let t50 = f(&v, &["link_tension_n", "p50"]);
    assert!((4.0..40.0).contains(&t50), "{t50}");
    assert!(f(&v, &["link_tension_n", "min"]) > 0.0);
    assert!(f(&v, &["link_tension_n", "p99"]) <= f(&v, &["link_tension_n", "max"]));
    let a50 = f(&v, &["payload_accel_mps2", "p50"]);
    assert!((5.0..100.0).contains(&a50), "{a50}");
    let passages = f(&v, &["gate_margin_m", "count"]);
    assert_eq!(passages, f(&v, &["gates_passed"]));
    let (p10, med) = (
        f(&v, &["gate_margin_m", "p10"]),
        f(&v, &["gate_margin_m", "median"]),
    );
    assert!(0.0 < p10 && p10 <= med && med < 0.75, "{p10} {med}");
    let by_gate = v["gate_margin_by_gate_m"].as_array().unwrap();
    assert_eq!(by_gate.len(), 7);
    let per_gate: f64 = by_gate.iter().map(|g| f(g, &["count"])).sum();
    assert_eq!(per_gate, passages);
    for e in v["per_episode"].as_array().unwrap() {
        assert!(f(e, &["gate_margin_min_m"]) >= f(&v, &["gate_margin_m", "min"]));
    }
    for ext in ["png", "svg", "json"] {
        assert!(report.join(format!("gate_margins.{ext}")).exists(), "{ext}");
    }
    let index = std::fs::read_to_string(report.join("index.html")).unwrap();
    assert!(index.contains("gate_margins.png"));
    // The built-in's bound file beside its task: the median read against it.
    let b = &v["bound"];
    assert_eq!(b["file"], "crates/tasks/configs/race1.bound.json");
    let ratio = f(&v, &["first_lap_s", "median"]) / f(b, &["first_lap_s"]);
    assert!((f(b, &["first_lap_ratio"]) - ratio).abs() < 1e-12);
    assert!(ratio > 1.0, "a policy slower than the planned lap: {ratio}");
}

/// hover3 reports the tension figures too (its links push in some steps: rigid links allow it).
#[test]
fn hover_reports_the_tension_terms() {
    let (v, _d) = eval("policies/hover3.onnx", &[]);
    let c = f(&v, &["compressed_fraction"]);
    assert!((0.0..=1.0).contains(&c));
    assert!(f(&v, &["link_tension_n", "min"]) <= f(&v, &["link_tension_n", "p50"]));
    assert!(f(&v, &["payload_accel_mps2", "count"]) > 0.0);
    assert!(v.get("gate_margin_m").is_none());
}
