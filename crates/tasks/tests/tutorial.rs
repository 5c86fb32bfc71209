//! The tutorial's task (`examples/waypoints/task.toml`, docs/tutorial.md) is an overlay of race1:
//! it resolves, and differs from race1 in its name and track only (and in the arena, which a race
//! task takes from its track).

use std::path::PathBuf;

use glam::DVec3;
use slung_tasks::registry::resolve_task;
use slung_tasks::Task;

fn tutorial_task() -> Task {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/waypoints/task.toml");
    resolve_task(path.to_str().unwrap(), &[]).unwrap()
}

#[test]
fn waypoints_task_is_race1_with_another_name_and_track() {
    let task = tutorial_task();
    let race1 = Task::builtin("race1").unwrap();
    let mut a: toml::Table = toml::from_str(task.to_toml()).unwrap();
    let mut b: toml::Table = toml::from_str(race1.to_toml()).unwrap();
    assert_eq!(a["name"].as_str(), Some("waypoints1"));
    for t in [&mut a, &mut b] {
        t.remove("name");
        t.remove("arena");
        t["task"]["race"].as_table_mut().unwrap().remove("track");
    }
    assert_eq!(a, b, "the overlay changes more than the name and the track");
    assert_eq!(task.obs_dim(), race1.obs_dim());
    assert_eq!(task.act_dim(), race1.act_dim());
}

#[test]
fn waypoints_track_is_the_documented_square() {
    let task = tutorial_task();
    let track = task.track().unwrap();
    assert_eq!(track.len(), 4);
    for (g, want) in track
        .gates
        .iter()
        .zip([[3.0, -3.0], [3.0, 3.0], [-3.0, 3.0], [-3.0, -3.0]])
    {
        assert_eq!(g.centre, DVec3::new(want[0], want[1], 2.5));
        assert_eq!(g.half, [1.5, 1.5]);
    }
    // Each waypoint's passing direction points along the square, counter-clockwise.
    for (k, g) in track.gates.iter().enumerate() {
        let next = track.gates[(k + 1) % 4].centre;
        assert!(
            g.normal().dot(next - g.centre) > 0.0,
            "gate {k} faces away from the next"
        );
    }
}
