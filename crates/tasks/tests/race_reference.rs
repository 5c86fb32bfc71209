//! Race reference lines: the tube cost of `[task.race.reference]` and the index it uses.

use glam::DVec3;
use slung_dynamics::StateRef;
use slung_tasks::{Rng, Task};

mod common;
use common::{coast, split_s};

/// `[task.race.reference]`: each step costs `weight` per metre beyond the tube around the
/// nearest line, exactly; nothing inside the tube; the term is logged; bad tables are refused
/// by name.
#[test]
fn reference_tube_costs_weight_per_metre_outside_it() {
    let base = slung_tasks::builtin_toml("race1").unwrap();
    let plain = Task::from_toml_str(base, "t").unwrap();
    let p = DVec3::new(-5.0, 4.5, 2.0);
    // Two lines: one 2 m above the payload's path (parallel to x), one far away.
    let with_line = |weight: f64, tube: f64| {
        let text = format!(
            "{base}\n[task.race.reference]\nweight = {weight}\ntube_m = {tube}\nlines = [[[-20.0, 4.5, 4.0], [20.0, 4.5, 4.0]], [[0.0, -30.0, 1.0], [1.0, -30.0, 1.0], [2.0, -30.0, 1.0]]]\n"
        );
        Task::from_toml_str(&text, "t").unwrap()
    };
    let (s0, _, out0) = coast(&plain, p, 3.0, true);
    let task = with_line(0.3, 0.5);
    assert_eq!(task.term_names(), &["progress", "reference_excess"]);
    let (s1, ep1, out1) = coast(&task, p, 3.0, true);
    assert_eq!(s0, s1, "the reference changes the reward only");
    let rf = task.race_config().unwrap().reference.as_ref().unwrap();
    let z = StateRef::new(&s1, task.model().layout())
        .payload_position()
        .z;
    assert!(
        (rf.distance(StateRef::new(&s1, task.model().layout()).payload_position()) - (4.0 - z))
            .abs()
            < 1e-12
    );
    let excess = 4.0 - z - 0.5;
    assert!(excess > 1.0);
    assert!((out0.reward - out1.reward - 0.3 * excess).abs() < 1e-12);
    assert!((ep1.terms[1] - excess).abs() < 1e-12);
    let (_, _, inside) = coast(&with_line(0.3, 2.5), p, 3.0, true);
    assert_eq!(inside.reward, out0.reward, "no cost inside the tube");
    let bad = |table: &str| {
        Task::from_toml_str(&format!("{base}\n[task.race.reference]\n{table}\n"), "t")
            .unwrap_err()
            .to_string()
    };
    let e = bad("weight = -1.0\ntube_m = 0.3\nlines = [[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]]");
    assert!(e.contains("task.race.reference.weight"), "{e}");
    let e = bad("weight = 1.0\ntube_m = 0.3\nlines = []");
    assert!(
        e.contains("task.race.reference.lines") && e.contains("at least one"),
        "{e}"
    );
    let e = bad("weight = 1.0\ntube_m = 0.3\nlines = [[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]], [[0.0, 0.0, 1.0]]]");
    assert!(
        e.contains("lines[1]") && e.contains("at least 2 points"),
        "{e}"
    );
    let e = bad("weight = 1.0\ntube_m = 0.3\nlines = [[[0.0, 0.0, 1.0], [1.0, 0.0, nan]]]");
    assert!(e.contains("lines[0][1]") && e.contains("finite"), "{e}");
    let e = bad("weight = 1.0\ntube = 0.3\nlines = [[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]]");
    assert!(e.contains("tube"), "{e}");
}

/// The indexed distance used in the reward equals the brute-force distance over every segment,
/// for points near and far from two lines: the split_s gate centres joined into a closed lap
/// (densified, so the index holds many runs of segments) and a short line with a degenerate
/// (zero-length) segment.
#[test]
fn reference_index_matches_the_brute_force_distance() {
    let track = split_s();
    let mut lap = Vec::new();
    for k in 0..track.len() {
        let (a, b) = (
            track.gates[k].centre,
            track.gates[(k + 1) % track.len()].centre,
        );
        for j in 0..25 {
            lap.push((a + (b - a) * (f64::from(j) / 25.0)).to_array());
        }
    }
    lap.push(track.gates[0].centre.to_array());
    let short = vec![[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [2.0, 1.0, 3.0]];
    let rf = slung_tasks::race::ReferenceConfig {
        weight: 1.0,
        tube_m: 0.3,
        lines: vec![lap, short],
    };
    assert!(rf.lines[0].len() > 4 * slung_tasks::race::ReferenceIndex::CHUNK);
    let index = slung_tasks::race::ReferenceIndex::new(&rf);
    let mut rng = Rng::new(4, 2);
    for k in 0..2000 {
        let spread = if k % 2 == 0 { 0.5 } else { 12.0 };
        let q = rf.lines[k % 2][k % rf.lines[k % 2].len()];
        let p = DVec3::from_array(q) + spread * rng.in_ball(1.0);
        let (fast, slow) = (index.distance(p), rf.distance(p));
        assert!((fast - slow).abs() < 1e-9, "{p}: {fast} vs {slow}");
        assert!((index.excess(p) - (slow - rf.tube_m).max(0.0)).abs() < 1e-9);
    }
}
