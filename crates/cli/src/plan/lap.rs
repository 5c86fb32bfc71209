//! A planned lap as `python -m slung_plan --json` writes it (`docs/plan.md`, "Output"), read
//! back and checked against its task: the nodes' times, states [the task's model, world
//! frame] and the per-quad wrench each holds over its interval, and the gate passages.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use serde::Deserialize;
use slung_dynamics::{Input, State, StateSpec};
use slung_tasks::Task;

/// A node's input as the planner writes it: a `slung sim` scenario's `wrench` input.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum NodeInput {
    /// Collective thrust [N] and moment [N m, quad body frame] per quad.
    Wrench {
        thrust: Vec<f64>,
        moment: Vec<[f64; 3]>,
    },
}

/// One node of the file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NodeFile {
    t: f64,
    state: StateSpec,
    #[serde(default)]
    dt: Option<f64>,
    #[serde(default)]
    input: Option<NodeInput>,
    #[serde(default)]
    motors: Option<Vec<[f64; 4]>>,
}

/// The fields of the file the report reads (the rest is kept as the summary).
#[derive(Debug, Deserialize)]
struct PlanFile {
    task: String,
    model: String,
    lap: String,
    lap_time_s: Option<f64>,
    phase_times_s: Vec<f64>,
    nodes: Vec<serde_json::Value>,
}

/// Which lap was planned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LapKind {
    /// From the task's nominal start at rest through every gate in order.
    First,
    /// The periodic lap from gate 1's plane back to it.
    Flying,
}

/// One node: time, state and the wrench held from it to the next node.
#[derive(Debug, Clone)]
pub struct Node {
    /// Time from the lap's start [s].
    pub t: f64,
    /// The state at `t` (the task model's layout).
    pub state: State,
    /// `[f, Mx, My, Mz]` per quad [N, N m body] held over `[t, t_next)`; empty at the last node.
    pub wrench: Vec<f64>,
}

/// A gate passage of the plan: the payload on gate `gate`'s plane at a phase's end node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Passage {
    /// Time [s].
    pub time_s: f64,
    /// Gate index (0-based, track order).
    pub gate: u32,
    /// The node it happens at.
    pub node: usize,
}

/// A converged full-model lap of a race task, checked against the task.
#[derive(Debug)]
pub struct PlannedLap {
    /// The task the lap was planned for (its track, model and control step).
    pub task: Task,
    /// First or flying lap.
    pub kind: LapKind,
    /// Lap time [s].
    pub lap_time_s: f64,
    /// Every node in time order.
    pub nodes: Vec<Node>,
    /// The passages in time order (first lap: gates 1…K; flying lap: gates 2…K, then 1).
    pub passages: Vec<Passage>,
    /// The file's JSON without its nodes.
    pub summary: serde_json::Value,
}

/// Reads and checks the plan file `path`; errors name the file and what is wrong with it.
pub fn read(path: &Path) -> Result<PlannedLap> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    parse(&text).with_context(|| format!("in plan file {}", path.display()))
}

fn parse(text: &str) -> Result<PlannedLap> {
    let mut value: serde_json::Value = serde_json::from_str(text).context("not JSON")?;
    let file: PlanFile = serde_path_to_error::deserialize(&value)
        .map_err(|e| anyhow!("field `{}`: {}", e.path(), e.inner()))?;
    if file.model != "full" {
        bail!(
            "a {} lap: the report draws full-model laps (`--model full`)",
            file.model
        );
    }
    let Some(lap_time_s) = file.lap_time_s else {
        bail!("`lap_time_s` is null: the solve did not converge, there is no lap to draw");
    };
    let kind = match file.lap.as_str() {
        "first" => LapKind::First,
        "flying" => LapKind::Flying,
        other => bail!("field `lap`: expected \"first\" or \"flying\", got {other:?}"),
    };
    let task = slung_tasks::resolve_task(&file.task, &[])
        .map_err(|e| anyhow!("field `task` ({}): {e}", file.task))?;
    let gates = match task.track() {
        Some(t) => t.gates.len(),
        None => bail!("field `task`: {} is not a race task", file.task),
    };
    if file.phase_times_s.len() != gates
        || file.phase_times_s.iter().any(|&d| d.is_nan() || d <= 0.0)
    {
        bail!(
            "field `phase_times_s`: expected {gates} positive durations (one per gate of {}), got {:?}",
            file.task,
            file.phase_times_s
        );
    }
    let nodes = nodes(&task, &file.nodes)?;
    let end = nodes.last().map(|n| n.t).unwrap_or(0.0);
    if (end - lap_time_s).abs() > 1e-6 {
        bail!("the last node is at t = {end} s, the lap time is {lap_time_s} s");
    }
    let passages = passages(&file.phase_times_s, &nodes, kind)?;
    if let Some(obj) = value.as_object_mut() {
        obj.remove("nodes");
    }
    Ok(PlannedLap {
        task,
        kind,
        lap_time_s,
        nodes,
        passages,
        summary: value,
    })
}

/// The nodes, checked: times from 0 in order, each interval's `dt` the next node's time less
/// its own, a wrench of the task's n quads on every node but the last, states of the model.
fn nodes(task: &Task, raw: &[serde_json::Value]) -> Result<Vec<Node>> {
    let model = task.model();
    let n = model.n();
    if raw.len() < 2 {
        bail!(
            "field `nodes`: expected at least 2 nodes, got {}",
            raw.len()
        );
    }
    let mut out: Vec<Node> = Vec::with_capacity(raw.len());
    let mut prev_dt = 0.0;
    for (k, v) in raw.iter().enumerate() {
        let node: NodeFile = serde_path_to_error::deserialize(v)
            .map_err(|e| anyhow!("nodes[{k}].{}: {}", e.path(), e.inner()))?;
        let state = node
            .state
            .to_state(model)
            .map_err(|e| anyhow!("nodes[{k}].state: {e}"))?;
        let last = k + 1 == raw.len();
        let wrench = match (node.input, last) {
            (Some(NodeInput::Wrench { thrust, moment }), false) => {
                if thrust.len() != n || moment.len() != n {
                    bail!(
                        "nodes[{k}].input.wrench: {} thrusts and {} moments for {n} quads",
                        thrust.len(),
                        moment.len()
                    );
                }
                let w = Input::pack(&thrust, &moment);
                Input::wrench(&w)
                    .validate(n)
                    .map_err(|e| anyhow!("nodes[{k}].input: {e}"))?;
                w
            }
            (None, true) => Vec::new(),
            (None, false) => bail!("nodes[{k}]: no `input` (every node but the last holds one)"),
            (Some(_), true) => bail!("nodes[{k}]: the last node holds no input"),
        };
        if let Some(m) = &node.motors {
            if m.len() != n {
                bail!("nodes[{k}].motors: {} quads, the task has {n}", m.len());
            }
        }
        match (k, out.last()) {
            (0, _) if node.t != 0.0 => bail!("nodes[0].t: the lap starts at 0, got {}", node.t),
            (_, Some(prev)) if (prev.t + prev_dt - node.t).abs() > 1e-9 * (1.0 + node.t) => bail!(
                "nodes[{k}].t = {} s, but nodes[{}] starts at {} s and lasts {prev_dt} s",
                node.t,
                k - 1,
                prev.t
            ),
            _ => {}
        }
        if !last {
            prev_dt = match node.dt {
                Some(dt) if dt.is_finite() && dt > 0.0 => dt,
                other => bail!("nodes[{k}].dt: expected a positive interval [s], got {other:?}"),
            };
        }
        out.push(Node {
            t: node.t,
            state,
            wrench,
        });
    }
    Ok(out)
}

/// The passages at the phases' end nodes: phase j of K ends on gate j (first lap) or gate
/// j + 1 mod K (flying lap, which starts on gate 0's plane).
fn passages(phases: &[f64], nodes: &[Node], kind: LapKind) -> Result<Vec<Passage>> {
    let k = phases.len();
    let intervals = nodes.len() - 1;
    if intervals % k != 0 {
        bail!("{intervals} intervals do not split into {k} phases of equal counts");
    }
    let per = intervals / k;
    let mut t = 0.0;
    let mut out = Vec::with_capacity(k);
    for (j, d) in phases.iter().enumerate() {
        t += d;
        let node = (j + 1) * per;
        if (nodes[node].t - t).abs() > 1e-6 {
            bail!(
                "phase {j} ends at {t} s by `phase_times_s`, its end node is at {} s",
                nodes[node].t
            );
        }
        let gate = match kind {
            LapKind::First => j,
            LapKind::Flying => (j + 1) % k,
        };
        out.push(Passage {
            time_s: nodes[node].t,
            gate: gate as u32,
            node,
        });
    }
    Ok(out)
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A two-phase, two-interval plan of `race1_circle`-like shape cannot be made by hand with
    /// real states, so the tests build a file from the task's hover state: node times and
    /// phase ends consistent, the payload not moving (enough for the reader's checks).
    pub fn hover_plan(task_name: &str, lap: &str) -> serde_json::Value {
        let task = slung_tasks::resolve_task(task_name, &[]).unwrap();
        let gates = task.track().unwrap().gates.len();
        let model = task.model();
        let state = State::hover(model, [0.0, 0.0, 2.0]);
        let spec = serde_json::to_value(StateSpec::from_state(&state)).unwrap();
        let thrust = model.static_hover_thrusts();
        let moment = vec![[0.0; 3]; model.n()];
        let dt = 0.1;
        let nodes: Vec<serde_json::Value> = (0..=gates)
            .map(|k| {
                let mut v = serde_json::json!({"t": k as f64 * dt, "state": spec});
                if k < gates {
                    v["dt"] = dt.into();
                    v["input"] =
                        serde_json::json!({"wrench": {"thrust": thrust, "moment": moment}});
                }
                v
            })
            .collect();
        serde_json::json!({
            "task": task_name, "model": "full", "lap": lap,
            "lap_time_s": gates as f64 * dt, "phase_times_s": vec![dt; gates],
            "solver": {"status": "Solve_Succeeded"}, "nodes": nodes,
        })
    }

    #[test]
    fn a_consistent_file_reads_with_its_passages() {
        let v = hover_plan("race1", "first");
        let lap = parse(&v.to_string()).unwrap();
        assert_eq!(lap.kind, LapKind::First);
        let gates: Vec<u32> = lap.passages.iter().map(|p| p.gate).collect();
        assert_eq!(gates, (0..lap.passages.len() as u32).collect::<Vec<_>>());
        assert!(lap.summary.get("nodes").is_none());
        assert_eq!(lap.summary["solver"]["status"], "Solve_Succeeded");
        let fly = parse(&hover_plan("race1", "flying").to_string()).unwrap();
        assert_eq!(fly.passages.last().unwrap().gate, 0);
        assert_eq!(fly.passages[0].gate, 1);
    }

    #[test]
    fn bad_files_are_refused_by_name() {
        type Edit = Box<dyn Fn(&mut serde_json::Value)>;
        let cases: Vec<(Edit, &str)> = vec![
            (
                Box::new(|v| v["lap_time_s"] = serde_json::Value::Null),
                "did not converge",
            ),
            (
                Box::new(|v| v["model"] = "pointmass".into()),
                "full-model laps",
            ),
            (Box::new(|v| v["lap"] = "second".into()), "field `lap`"),
            (Box::new(|v| v["task"] = "hover1".into()), "not a race task"),
            (
                Box::new(|v| v["nodes"][1]["dt"] = 0.5.into()),
                "lasts 0.5 s",
            ),
            (
                Box::new(|v| {
                    v["nodes"][0]["input"]["wrench"]["thrust"] = serde_json::json!([1.0, 2.0])
                }),
                "nodes[0].input.wrench",
            ),
            (
                Box::new(|v| v["nodes"][2]["state"]["payload"]["velocity"] = "x".into()),
                "nodes[2].state",
            ),
            (
                Box::new(|v| v["phase_times_s"] = serde_json::json!([1.0])),
                "phase_times_s",
            ),
        ];
        for (edit, want) in cases {
            let mut v = hover_plan("race1", "first");
            edit(&mut v);
            let e = format!("{:#}", parse(&v.to_string()).unwrap_err());
            assert!(e.contains(want), "expected {want:?} in: {e}");
        }
    }
}
