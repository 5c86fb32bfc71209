//! `slung eval --report DIR`: the report's files, their contracts (the summary is the `--json`
//! object and the eval flies the same with or without a report; the figures plot the numbers
//! the CSV holds; the physics the CSV records), and what it does in a directory that exists.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `slung eval` of `policy` on 2 episodes, one thread, quiet, plus `extra` arguments.
fn eval(policy: &str, extra: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slung"))
        .current_dir(root())
        .args(["eval", "--policy", &format!("policies/{policy}.onnx")])
        .args([
            "--episodes",
            "2",
            "--seed",
            "4",
            "--threads",
            "1",
            "--quiet",
        ])
        .args(extra)
        .output()
        .unwrap()
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "slung eval failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The CSV as columns by header name.
fn read_csv(path: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), header.len(), "every row has every column");
        for (c, f) in cols.iter_mut().zip(fields) {
            c.push(f.parse().unwrap());
        }
    }
    header.into_iter().zip(cols).collect()
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// `a` and `b` hold the same numbers: the CSV's are parsed exactly (std), the sidecar's by
/// serde_json, whose default float parser may be one unit off in the last place.
fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x == y || (x - y).abs() <= f64::EPSILON * x.abs().max(y.abs()))
}

/// Asserts [`same`], printing only the first difference.
#[track_caller]
fn assert_same(plotted: &[f64], csv: &[f64], what: &str) {
    if !same(plotted, csv) {
        let k = plotted
            .iter()
            .zip(csv)
            .position(|(x, y)| !same(&[*x], &[*y]));
        panic!(
            "{what}: the figure plots {} values, the CSV has {}; first difference at {k:?}: {:?} vs {:?}",
            plotted.len(),
            csv.len(),
            k.map(|k| plotted[k]),
            k.map(|k| csv[k])
        );
    }
}

fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    (info.width, info.height)
}

#[test]
fn race_report_figures_plot_the_csv_and_the_eval_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r");
    let json = dir.path().join("plain.json");
    let with = eval(
        "race3",
        &[
            "--report".as_ref(),
            report.as_os_str(),
            "--json".as_ref(),
            dir.path().join("with.json").as_os_str(),
        ],
    );
    ok(&with);
    let without = eval("race3", &["--json".as_ref(), json.as_os_str()]);
    ok(&without);
    // Same flights, same table, same summary; summary.json is the --json object byte for byte.
    assert_eq!(with.stdout, without.stdout);
    let plain = std::fs::read(&json).unwrap();
    assert_eq!(std::fs::read(report.join("summary.json")).unwrap(), plain);
    assert_eq!(std::fs::read(dir.path().join("with.json")).unwrap(), plain);

    for f in [
        "index.html",
        "replay.html",
        "lap_times.png",
        "lap_times.svg",
    ] {
        assert!(report.join(f).is_file(), "{f} missing");
    }
    let index = std::fs::read_to_string(report.join("index.html")).unwrap();
    assert!(index.contains("href=\"replay.html\"") && index.contains("best/path3d.png"));
    for sub in ["best", "median"] {
        for stem in ["path3d", "speed", "thrust", "body_rates", "tensions"] {
            let png = report.join(sub).join(format!("{stem}.png"));
            let (w, h) = png_size(&png);
            assert!(w >= 800 && h >= 400, "{} is {w}×{h}", png.display());
            let svg =
                std::fs::read_to_string(report.join(sub).join(format!("{stem}.svg"))).unwrap();
            assert!(svg.starts_with("<svg") && svg.contains("time [s]") == (stem != "path3d"));
        }
    }

    let csv = read_csv(&report.join("best/trajectory.csv"));
    let fig: Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("best/figures.json")).unwrap())
            .unwrap();
    let summary: Value = serde_json::from_slice(&plain).unwrap();
    // The best episode is the one with the lowest first lap.
    let best = summary["per_episode"]
        .as_array()
        .unwrap()
        .iter()
        .min_by(|a, b| {
            a["first_lap_s"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["first_lap_s"].as_f64().unwrap())
        })
        .unwrap();
    assert_eq!(fig["episode"], best["episode"]);
    let time = &csv["time [s]"];
    assert_same(&f64s(&fig["time_s"]), time, "time");
    // One row per control step the episode flew (up to the time limit or its crash), plus the
    // final state.
    let steps = (best["duration_s"].as_f64().unwrap() / 0.02).round() as usize;
    assert_eq!(time.len(), steps + 1);
    for i in 0..3 {
        // The thrust figure plots exactly the CSV's applied thrust, against the model's limit
        // (the seed's 4 motors × 8.299 N).
        let thrust = &csv[&format!("quad{i}_thrust [N; quad body z]")];
        assert_same(&f64s(&fig["thrust_n"][i]), thrust, "thrust");
        let limit = &csv[&format!("quad{i}_thrust_limit [N]")];
        assert!(limit
            .iter()
            .all(|&l| l == fig["thrust_limit_n"].as_f64().unwrap()));
        assert!((limit[0] - 4.0 * 8.299).abs() < 1e-9);
        assert!(thrust.iter().all(|&f| (0.0..=limit[0] + 1e-9).contains(&f)));
        let tension = &csv[&format!("quad{i}_link_tension [N; + pulls - pushes]")];
        assert_same(&f64s(&fig["link_tension_n"][i]), tension, "tension");
        // Commanded rates stay within the seed's limits [8, 8, 4] rad/s.
        for (k, (axis, lim)) in [("x", 8.0), ("y", 8.0), ("z", 4.0)].into_iter().enumerate() {
            let cmd = &csv[&format!("quad{i}_commanded_body_rate_{axis} [rad/s; quad body]")];
            let plotted: Vec<f64> = fig["commanded_body_rate_radps"][i]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v[k].as_f64().unwrap())
                .collect();
            assert_same(&plotted, cmd, "commanded body rate");
            assert!(cmd.iter().all(|c| c.abs() <= lim + 1e-12));
        }
    }
    // Gate passages: as many as the summary counts, and the CSV's counter steps at each.
    let passages = fig["gate_passages"].as_array().unwrap();
    assert_eq!(
        passages.len() as u64,
        best["gates_passed"].as_u64().unwrap()
    );
    let passed = &csv["gates_passed [count]"];
    for (k, p) in passages.iter().enumerate() {
        let t = p["time_s"].as_f64().unwrap();
        let row = time.iter().position(|&x| (x - t).abs() < 1e-9).unwrap();
        assert_eq!(passed[row], (k + 1) as f64);
        assert_eq!(passed[row - 1], k as f64);
    }
    // Speed is |v0| of the CSV's velocity columns, rounded as the CSV rounds velocities
    // (0.1 mm/s).
    let v: Vec<f64> = (0..time.len())
        .map(|r| {
            ["x", "y", "z"]
                .iter()
                .map(|a| csv[&format!("payload_velocity_{a} [m/s; world]")][r].powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let speed = f64s(&fig["payload_speed_mps"]);
    assert_eq!(speed.len(), v.len());
    assert!(v
        .iter()
        .zip(&speed)
        .all(|(a, b)| (a - b).abs() <= 0.5e-4 + 1e-12));
    // Lap-time histogram data: every first and flying lap of every episode.
    let laps: Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("lap_times.json")).unwrap())
            .unwrap();
    assert_eq!(
        laps["first_lap_s"].as_array().unwrap().len() as u64,
        summary["first_lap_s"]["count"].as_u64().unwrap()
    );
    assert_eq!(
        laps["flying_lap_s"].as_array().unwrap().len() as u64,
        summary["lap_time_s"]["count"].as_u64().unwrap()
    );
}

#[test]
fn hover_report_plots_the_distance_to_the_goal() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("h");
    ok(&eval("hover3", &["--report".as_ref(), report.as_os_str()]));
    assert!(!report.join("lap_times.png").exists());
    for sub in ["best", "median"] {
        let csv = read_csv(&report.join(sub).join("trajectory.csv"));
        let fig: Value = serde_json::from_str(
            &std::fs::read_to_string(report.join(sub).join("figures.json")).unwrap(),
        )
        .unwrap();
        let plotted = f64s(&fig["goal_distance_m"]);
        // hover3's goal is [0, 0, 5]; distances are kept, like positions, to 0.1 mm.
        for (r, d) in plotted.iter().enumerate() {
            let p = ["x", "y", "z"].map(|a| csv[&format!("payload_position_{a} [m; world]")][r]);
            let want = (p[0].powi(2) + p[1].powi(2) + (p[2] - 5.0).powi(2)).sqrt();
            assert!(
                (d - want).abs() <= 0.5e-4 + 1e-12,
                "row {r}: plotted {d}, CSV gives {want}"
            );
        }
        assert!(report.join(sub).join("goal_distance.png").is_file());
        // Link tensions at the start: the static hover carries the payload, all links pull.
        let t0 = &csv["quad0_link_tension [N; + pulls - pushes]"];
        assert!(t0[0] > 0.0);
    }
}

#[test]
fn report_into_an_existing_directory_writes_only_its_own_files() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r");
    std::fs::create_dir_all(report.join("best")).unwrap();
    std::fs::write(report.join("notes.txt"), "mine").unwrap();
    std::fs::write(report.join("best/mine.csv"), "a,b\n").unwrap();
    std::fs::write(report.join("index.html"), "stale").unwrap();
    ok(&eval("hover1", &["--report".as_ref(), report.as_os_str()]));
    // Other files are untouched; the report's own are (re)written.
    assert_eq!(
        std::fs::read_to_string(report.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        std::fs::read_to_string(report.join("best/mine.csv")).unwrap(),
        "a,b\n"
    );
    let index = std::fs::read_to_string(report.join("index.html")).unwrap();
    assert!(index.starts_with("<!DOCTYPE html>"));
    assert!(report.join("best/trajectory.csv").is_file());
    // A path that exists but is not a directory is refused, naming it.
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = eval("hover1", &["--report".as_ref(), file.as_os_str()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("exists and is not a directory") && err.contains("a-file"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn quiet_silences_progress_and_progress_goes_to_stderr_only() {
    let quiet = eval("hover1", &[]);
    ok(&quiet);
    assert!(
        quiet.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&quiet.stderr)
    );
    let loud = Command::new(env!("CARGO_BIN_EXE_slung"))
        .current_dir(root())
        .args([
            "eval",
            "--policy",
            "policies/hover1.onnx",
            "--episodes",
            "2",
        ])
        .args(["--seed", "4", "--threads", "1"])
        .output()
        .unwrap();
    ok(&loud);
    // Not a terminal: plain progress lines on stderr; stdout is the same table.
    let err = String::from_utf8_lossy(&loud.stderr);
    assert!(
        err.contains("eval: ") && err.contains("steps (100%)"),
        "{err}"
    );
    assert_eq!(loud.stdout, quiet.stdout);
}

/// Bytes of all files under `dir`, recursively.
fn dir_bytes(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let meta = e.metadata().unwrap();
            if meta.is_dir() {
                dir_bytes(&e.path())
            } else {
                meta.len()
            }
        })
        .sum()
}

#[test]
fn a_race_report_of_20_episodes_stays_below_10_mb() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r");
    let out = Command::new(env!("CARGO_BIN_EXE_slung"))
        .current_dir(root())
        .args([
            "eval",
            "--policy",
            "policies/race3.onnx",
            "--episodes",
            "20",
        ])
        .args(["--seed", "0", "--threads", "1", "--quiet", "--report"])
        .arg(&report)
        .output()
        .unwrap();
    ok(&out);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("summary.json")).unwrap())
            .unwrap();
    // Frames the replay holds: one per control step of each episode, plus its final state; a
    // full race3 episode (32 s at 0.02 s) has 1601.
    let frames: Vec<u64> = summary["per_episode"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e["duration_s"].as_f64().unwrap() / 0.02).round() as u64 + 1)
        .collect();
    assert_eq!(frames.len(), 20);
    assert!(frames.iter().all(|&f| f <= 1601));
    // The replay is what grows with the episodes: 16-bit frames of 56 bytes, 74⅔ in base64,
    // beside three.js and the page (under 0.6 MB).
    let frame_b64 = 56.0 * 4.0 / 3.0;
    let replay = std::fs::metadata(report.join("replay.html")).unwrap().len();
    let page = replay as f64 - frame_b64 * frames.iter().sum::<u64>() as f64;
    assert!(
        (500_000.0..600_000.0).contains(&page),
        "replay.html: {replay} bytes, {page} besides the frames"
    );
    // The whole directory, and what it would hold if every episode flew its full 32 s (the
    // best and median episodes, whose CSVs and figures it holds, already do).
    let total = dir_bytes(&report);
    let missing: u64 = frames.iter().map(|f| 1601 - f).sum();
    let worst = total as f64 + frame_b64 * missing as f64;
    assert!(
        worst < 10e6,
        "the report holds {total} bytes, {worst} with 20 full episodes"
    );
    for sub in ["best", "median"] {
        let csv = std::fs::read_to_string(report.join(sub).join("trajectory.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1602, "{sub}: a full episode");
        // 88 columns of short decimals: under 8 bytes a value on average, comma included.
        assert!(
            csv.len() < 1602 * 88 * 8,
            "{sub}/trajectory.csv: {} bytes",
            csv.len()
        );
    }
}
