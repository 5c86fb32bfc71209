//! `slung plan --report DIR`: the planned lap drawn as `slung eval --report` draws an episode
//! (`docs/report.md`): `summary.json` (the plan file without its nodes), `index.html`, the
//! 3D `replay.html`, `gate_margins.*`, and under `best/` and `median/` (the one planned lap)
//! `trajectory.csv`, `figures.json` and the path, speed, thrust, body-rate and tension figures.
//!
//! The plan's nodes are unevenly spaced (each phase has its own duration), the report's samples
//! are at the task's control step `dt`: the sample at `t = k dt` is integrated from the node
//! before it under that node's wrench (RK4 steps of at most [`SAMPLE_STEP_S`], the planner's
//! own model and input: `slung sim` of the interval), so every sample lies on the planned
//! trajectory; the lap's last node is the last sample. A plan commands wrenches, not body
//! rates: a sample's "commanded" body rates are its actual ones, its thrust the planned one, and
//! its `action` the body-rate policy action that would command both (`Task::action_to_input`
//! inverted: rates over the command range, thrust mapped onto [−1, 1]), clipped to [−1, 1].

use std::path::Path;

use anyhow::Result;
use glam::DVec3;
use slung_dynamics::{link_tensions, Input, Integrator, Model, Scratch, State, StateRef};

use super::lap::{read, LapKind, PlannedLap};
use crate::eval::report::{
    write_report, EpisodeTrace, GateMargins, GatePassage, PayloadSample, QuadSample, Recording,
    ReportInput, Sample, Scene,
};

/// Longest integration step [s] from a node to a sample.
pub const SAMPLE_STEP_S: f64 = 1e-3;

/// Writes the report of the plan file `plan` into `dir`.
pub fn write(plan: &Path, dir: &Path) -> Result<()> {
    let lap = read(plan)?;
    let recording = recording(&lap);
    let margins = gate_margins(&lap);
    let mut summary = lap.summary.clone();
    summary["report"] = serde_json::json!({
        "plan": plan.display().to_string(),
        "sample_dt_s": recording.scene.dt,
        "samples": recording.episodes[0].samples.len(),
    });
    let what = match lap.kind {
        LapKind::First => "first lap [s]",
        LapKind::Flying => "flying lap [s]",
    };
    write_report(
        dir,
        &ReportInput {
            summary_json: &serde_json::to_string_pretty(&summary)?,
            recording: &recording,
            figure: vec![Some(lap.lap_time_s)],
            fallback: vec![0.0],
            figure_name: what,
            labels: vec![format!(
                "planned {} {:.3} s",
                what.trim_end_matches(" [s]"),
                lap.lap_time_s
            )],
            laps: None,
            gate_margins: Some(margins),
        },
    )?;
    eprintln!(
        "slung plan: report of the {:.3} s lap in {} ({} samples at {} s)",
        lap.lap_time_s,
        dir.display(),
        recording.episodes[0].samples.len(),
        recording.scene.dt
    );
    Ok(())
}

/// The state at `t` [s]: node `k`'s state (the last node at or before `t`) integrated for
/// `t − t_k` under its wrench, in equal RK4 steps of at most [`SAMPLE_STEP_S`].
fn state_at(lap: &PlannedLap, t: f64, scratch: &mut Scratch) -> (State, Vec<f64>) {
    let model = lap.task.model();
    let last = lap.nodes.len() - 1;
    let k = lap.nodes[..last]
        .iter()
        .rposition(|n| n.t <= t)
        .unwrap_or(0);
    let node = &lap.nodes[k];
    let mut state = node.state.clone();
    let tau = (t - node.t).max(0.0);
    let steps = (tau / SAMPLE_STEP_S).ceil() as usize;
    for _ in 0..steps {
        Integrator::Rk4.step(
            model,
            state.as_mut_slice(),
            &Input::wrench(&node.wrench),
            tau / steps as f64,
            scratch,
        );
    }
    (state, node.wrench.clone())
}

/// The planned lap as one recorded episode: samples at `k dt` up to the lap time, then the last
/// node; the passages at the phases' end nodes.
pub fn recording(lap: &PlannedLap) -> Recording {
    let scene = Scene::of(&lap.task);
    let model = lap.task.model();
    let mut scratch = Scratch::new(model);
    let dt = scene.dt;
    let steps = (lap.lap_time_s / dt - 1e-9).floor() as usize;
    let mut samples = Vec::with_capacity(steps + 2);
    for k in 0..=steps {
        let t = k as f64 * dt;
        let (state, wrench) = state_at(lap, t, &mut scratch);
        samples.push(sample(lap, model, t, &state, &wrench, &mut scratch));
    }
    let end = lap.nodes.last().expect("a plan has nodes");
    let held = &lap.nodes[lap.nodes.len() - 2].wrench;
    samples.push(sample(lap, model, end.t, &end.state, held, &mut scratch));
    Recording {
        scene,
        episodes: vec![EpisodeTrace {
            episode: 0,
            samples,
            passages: lap
                .passages
                .iter()
                .map(|p| GatePassage {
                    time_s: p.time_s,
                    gate: p.gate,
                })
                .collect(),
        }],
    }
}

/// Gates passed by `t` [s] and the next gate's index.
fn progress(lap: &PlannedLap, t: f64) -> (u32, u32) {
    let passed = lap.passages.iter().filter(|p| p.time_s <= t + 1e-9).count();
    let gates = lap.passages.len() as u32;
    let next = match lap.kind {
        LapKind::First => passed as u32 % gates,
        LapKind::Flying => (passed as u32 + 1) % gates,
    };
    (passed as u32, next)
}

fn sample(
    lap: &PlannedLap,
    model: &Model,
    t: f64,
    state: &State,
    wrench: &[f64],
    scratch: &mut Scratch,
) -> Sample {
    let s = StateRef::new(state.as_slice(), model.layout());
    let tensions = link_tensions(model, state.as_slice(), &Input::wrench(wrench), scratch);
    let act = &model.actuator;
    let fmax = 4.0 * act.max_motor_thrust;
    let quads = (0..model.n())
        .map(|i| {
            let omega = s.quad_angular_velocity(i);
            let thrust = wrench[4 * i];
            let unit = |v: f64| v.clamp(-1.0, 1.0) as f32;
            QuadSample {
                position: s.quad_position(model, i),
                velocity: s.quad_velocity(model, i),
                attitude: s.quad_attitude(i),
                body_rate: omega,
                action: [
                    unit(omega.x / act.max_body_rate.x),
                    unit(omega.y / act.max_body_rate.y),
                    unit(omega.z / act.max_body_rate.z),
                    unit(2.0 * thrust / fmax - 1.0),
                ],
                commanded_body_rate: omega.clamp(-act.max_body_rate, act.max_body_rate),
                commanded_thrust: thrust,
                thrust,
                tension: tensions[i],
            }
        })
        .collect();
    let (gates_passed, next_gate) = progress(lap, t);
    Sample {
        time: t,
        payload: PayloadSample::of(&s),
        quads,
        next_gate,
        gates_passed,
    }
}

/// The payload's margin to the frame at each passage node (one passage per gate).
fn gate_margins(lap: &PlannedLap) -> GateMargins {
    let gates = &lap.task.track().expect("a race task").gates;
    let model = lap.task.model();
    let mut per_gate_m = vec![Vec::new(); gates.len()];
    for p in &lap.passages {
        let g = &gates[p.gate as usize];
        let x: DVec3 =
            StateRef::new(lap.nodes[p.node].state.as_slice(), model.layout()).payload_position();
        per_gate_m[p.gate as usize].push(g.edge_margin(g.local(x)));
    }
    GateMargins { per_gate_m }
}

#[cfg(test)]
mod tests {
    use super::super::lap::tests::hover_plan;
    use super::*;

    fn lap_of(v: &serde_json::Value) -> PlannedLap {
        let dir = std::env::temp_dir().join(format!("slung-plan-lap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join(format!("{}.json", v["lap"].as_str().unwrap()));
        std::fs::write(&f, v.to_string()).unwrap();
        read(&f).unwrap()
    }

    /// At the hover thrusts the nodes' hover state stays put: every sample is at rest where
    /// the nodes are, and the tensions carry the payload's weight.
    #[test]
    fn samples_are_at_the_control_step_and_on_the_trajectory() {
        let lap = lap_of(&hover_plan("race1", "first"));
        let rec = recording(&lap);
        let tr = &rec.episodes[0];
        let dt = rec.scene.dt;
        let n_steps = (lap.lap_time_s / dt - 1e-9).floor() as usize;
        assert_eq!(tr.samples.len(), n_steps + 2);
        let start = StateRef::new(lap.nodes[0].state.as_slice(), lap.task.model().layout())
            .payload_position();
        for (k, s) in tr.samples.iter().enumerate().take(n_steps + 1) {
            assert!((s.time - k as f64 * dt).abs() < 1e-12);
            assert!((s.payload.position - start).length() < 1e-6, "{k}");
            assert!(s.payload.velocity.length() < 1e-6);
            let m = lap.task.model();
            let weight = m.payload_mass * m.gravity;
            assert!(
                (s.quads[0].tension - weight).abs() < 1e-3 * weight,
                "{}",
                s.quads[0].tension
            );
        }
        assert_eq!(tr.samples.last().unwrap().time, lap.lap_time_s);
        assert_eq!(tr.passages.len(), lap.task.track().unwrap().gates.len());
        let (passed, next) = progress(&lap, lap.lap_time_s);
        assert_eq!((passed as usize, next), (tr.passages.len(), 0));
    }

    #[test]
    fn the_report_is_written() {
        let v = hover_plan("race1", "flying");
        let dir = std::env::temp_dir().join(format!("slung-plan-report-{}", std::process::id()));
        let f = std::env::temp_dir().join(format!("slung-plan-report-{}.json", std::process::id()));
        std::fs::write(&f, v.to_string()).unwrap();
        write(&f, &dir).unwrap();
        for name in [
            "summary.json",
            "index.html",
            "replay.html",
            "gate_margins.png",
            "median/tensions.svg",
            "best/trajectory.csv",
        ] {
            assert!(dir.join(name).exists(), "{name}");
        }
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert!(summary.get("nodes").is_none());
        let lap = lap_of(&v);
        assert_eq!(
            summary["report"]["samples"].as_u64(),
            Some(recording(&lap).episodes[0].samples.len() as u64)
        );
        std::fs::remove_dir_all(&dir).ok();
        std::fs::remove_file(&f).ok();
    }
}
