//! `replay.html` in a real browser: headless Chromium (the Debian package `chromium`, installed
//! with apt-get when missing) opens the report's replay from the file system with the network
//! blocked (a dead proxy, every host name unresolvable, and the page's own Content Security
//! Policy) and checks that
//! - no error reaches the console (the page's error hooks, and Chromium's console log);
//! - the scene renders: where the payload is drawn the pixels are not the background, both in
//!   the page's own read-back and in Chromium's screenshot of the window;
//! - scrubbing the time slider to its end puts the payload at the last recorded position (the
//!   last row of the best episode's trajectory.csv, to the page's sub-millimetre grid).
//!
//! The page checks itself when opened with `#selftest` and writes its result as JSON into
//! `<pre id="selftest">`, which `--dump-dom` returns.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn on_path(name: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|p| {
        std::env::split_paths(&p)
            .map(|d| d.join(name))
            .find(|f| f.is_file())
    })
}

/// The chromium binary, installed from Debian's packages when missing. `None` only where
/// apt-get itself is not available (the test then says so and checks nothing).
fn chromium() -> Option<PathBuf> {
    if let Some(p) = on_path("chromium") {
        return Some(p);
    }
    on_path("apt-get")?;
    let install = || {
        Command::new("apt-get")
            .args(["install", "-y", "--no-install-recommends", "chromium"])
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .is_ok_and(|s| s.success())
    };
    if !install() {
        let updated = Command::new("apt-get")
            .arg("update")
            .status()
            .is_ok_and(|s| s.success());
        assert!(updated && install(), "apt-get could not install chromium");
    }
    Some(on_path("chromium").expect("chromium installed but not on PATH"))
}

/// Runs headless Chromium on `url` with the network blocked; returns (stdout, stderr).
fn run_chromium(bin: &Path, profile: &Path, url: &str, extra: &[String]) -> (String, String) {
    let out = Command::new(bin)
        .args([
            "--headless=new",
            "--no-sandbox",
            "--no-first-run",
            "--disable-extensions",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--proxy-server=127.0.0.1:9",
            "--host-resolver-rules=MAP * ~NOTFOUND",
            "--window-size=1000,700",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            // Lets the page's timers run (the self-test waits 0.2 s after load)
            // before the DOM is dumped or the screenshot taken.
            "--virtual-time-budget=4000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("running chromium");
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Console lines Chromium logged that are errors: uncaught exceptions, blocked or failed loads.
fn console_errors(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.contains(":CONSOLE"))
        .filter(|l| {
            [
                "Uncaught",
                "violates",
                "Failed to load",
                "ERR_",
                "Error",
                "error",
            ]
            .iter()
            .any(|w| l.contains(w))
        })
        .collect()
}

fn last_csv_position(csv: &Path) -> [f64; 3] {
    let text = std::fs::read_to_string(csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|f| f.parse().unwrap())
        .collect();
    ["x", "y", "z"].map(|a| {
        let name = format!("payload_position_{a} [m; world]");
        last[header.iter().position(|h| *h == name).unwrap()]
    })
}

#[test]
fn replay_renders_and_scrubs_offline_in_headless_chromium() {
    let Some(bin) = chromium() else {
        eprintln!("SKIPPED: no chromium and no apt-get to install it; replay.html not checked");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r");
    let out = Command::new(env!("CARGO_BIN_EXE_slung"))
        .current_dir(root())
        .args(["eval", "--policy", "policies/race3.onnx", "--episodes", "2"])
        .args(["--threads", "1", "--quiet", "--report"])
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = report.join("replay.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("src=\"http") && !html.contains("<script src"));
    let url = format!("file://{}#selftest", page.display());

    let (dom, log) = run_chromium(&bin, &dir.path().join("p1"), &url, &["--dump-dom".into()]);
    // The last one: the page's script mentions the element in a comment.
    let start = dom
        .rfind("<pre id=\"selftest\">")
        .unwrap_or_else(|| panic!("the page wrote no self-test result; console: {log}"))
        + "<pre id=\"selftest\">".len();
    let end = start + dom[start..].find("</pre>").unwrap();
    let text = dom[start..end]
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let r: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(r["errors"], serde_json::json!([]), "page errors: {r}");
    assert!(r.get("exception").is_none(), "{r}");
    let errors = console_errors(&log);
    assert!(errors.is_empty(), "console errors: {errors:?}");
    assert!(r["ok"].as_bool().unwrap(), "self-test failed: {r}");
    let bg: Vec<u64> = r["background"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    let differs = |px: &[u64]| px.iter().zip(&bg).map(|(a, b)| a.abs_diff(*b)).sum::<u64>() > 30;
    for when in ["start", "end"] {
        let px: Vec<u64> = r[when]["pixel"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert!(
            differs(&px),
            "{when}: payload pixel {px:?} is the background {bg:?}"
        );
    }
    // Scrubbed to the end: the payload is where the recording ends, to the page's position
    // grid (half a step, under 0.5 mm), the CSV's rounding (0.05 mm) and f32.
    let best = r["episode"].as_u64().unwrap();
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("summary.json")).unwrap())
            .unwrap();
    let first_laps: Vec<f64> = summary["per_episode"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["first_lap_s"].as_f64().unwrap())
        .collect();
    let want_best = (0..first_laps.len())
        .min_by(|&a, &b| first_laps[a].total_cmp(&first_laps[b]))
        .unwrap() as u64;
    assert_eq!(best, want_best, "the replay opens on the best episode");
    let last = last_csv_position(&report.join("best/trajectory.csv"));
    let step = r["positionStep"].as_f64().unwrap();
    assert!(step > 0.0 && step < 1e-3, "position step {step} m");
    for k in 0..3 {
        let shown = r["end"]["shown"][k].as_f64().unwrap();
        assert!(
            (shown - last[k]).abs() <= 0.5 * step + 0.5e-4 + 1e-5,
            "axis {k}: shown {shown}, recorded {}",
            last[k]
        );
    }
    assert_eq!(r["end"]["time"], r["end"]["duration"]);

    // The window as Chromium paints it (its viewport may differ from --dump-dom's): the
    // self-test's camera follows the payload, so the payload's colour fills a disc at the
    // centre of the 3D view (the window less the 48 px control bar).
    let shot = dir.path().join("shot.png");
    let (_, log2) = run_chromium(
        &bin,
        &dir.path().join("p2"),
        &url,
        &[format!("--screenshot={}", shot.display())],
    );
    let errors = console_errors(&log2);
    assert!(errors.is_empty(), "console errors: {errors:?}");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let (w, h, ch) = (
        info.width as usize,
        info.height as usize,
        info.color_type.samples(),
    );
    let payload = r["start"]["pixel"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap());
    let payload: Vec<u64> = payload.collect();
    let (mut count, mut sx, mut sy) = (0usize, 0usize, 0usize);
    for y in 0..h {
        for x in 0..w {
            let px = &buf[(y * w + x) * ch..(y * w + x) * ch + 3];
            let d: u64 = px
                .iter()
                .zip(&payload)
                .map(|(&a, &b)| u64::from(a).abs_diff(b))
                .sum();
            if d < 40 {
                count += 1;
                sx += x;
                sy += y;
            }
        }
    }
    assert!(
        count >= 50,
        "the payload's colour covers {count} px of the screenshot"
    );
    let (cx, cy) = (sx as f64 / count as f64, sy as f64 / count as f64);
    let (vx, vy) = (w as f64 / 2.0, (h as f64 - 48.0) / 2.0);
    assert!(
        (cx - vx).abs() < 40.0 && (cy - vy).abs() < 40.0,
        "payload drawn around ({cx:.0}, {cy:.0}), the view's centre is ({vx:.0}, {vy:.0})"
    );
    let centre = &buf[((vy as usize) * w + vx as usize) * ch..][..3];
    let centre: Vec<u64> = centre.iter().map(|&v| u64::from(v)).collect();
    assert!(
        differs(&centre),
        "centre pixel {centre:?} is the background {bg:?}"
    );
}
