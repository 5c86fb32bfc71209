//! `slung sim SCENARIO.json [--out TRAJ.csv] [--every K]`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use slung_dynamics::{presets, Input, Integrator, Model, Scratch, StateSpec, SystemSpec};

/// Arguments of `slung sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Scenario file (JSON): system, state, input, duration, dt, integrator.
    scenario: PathBuf,
    /// Write the trajectory as CSV here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write every K-th step to the CSV (the first and last steps are always written).
    #[arg(long, default_value_t = 1)]
    every: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Scenario {
    system: serde_json::Value,
    state: StateSpec,
    input: InputSpec,
    duration: f64,
    dt: f64,
    #[serde(default)]
    integrator: Integrator,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum InputSpec {
    Wrench {
        thrust: Vec<f64>,
        moment: Vec<[f64; 3]>,
    },
    Rates {
        thrust: Vec<f64>,
        body_rates: Vec<[f64; 3]>,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PresetRef {
    preset: String,
}

#[derive(Debug, Serialize)]
struct QuadOut {
    position: [f64; 3],
    velocity: [f64; 3],
}

#[derive(Debug, Serialize)]
struct SimOut {
    time: f64,
    state: StateSpec,
    quads: Vec<QuadOut>,
    energy: f64,
}

fn parse_system(v: serde_json::Value) -> Result<SystemSpec> {
    if v.get("preset").is_some() {
        let p: PresetRef = serde_path_to_error::deserialize(v)
            .map_err(|e| anyhow!("system.{}: {}", e.path(), e.inner()))?;
        return presets::by_name(&p.preset).map_err(|e| anyhow!("system.preset: {e}"));
    }
    serde_path_to_error::deserialize(v).map_err(|e| anyhow!("system.{}: {}", e.path(), e.inner()))
}

/// A validated scenario.
struct Loaded {
    model: Model,
    state: slung_dynamics::State,
    values: Vec<f64>,
    mode: slung_dynamics::InputMode,
    duration: f64,
    dt: f64,
    integrator: Integrator,
}

/// Parses and validates a scenario; errors name the field.
fn load(text: &str) -> Result<Loaded> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let sc: Scenario = serde_path_to_error::deserialize(de)
        .map_err(|e| anyhow!("scenario field `{}`: {}", e.path(), e.inner()))?;
    let spec = parse_system(sc.system)?;
    let model = Model::new(&spec).map_err(|e| anyhow!("system: {e}"))?;
    let state = sc
        .state
        .to_state(&model)
        .map_err(|e| anyhow!("state: {e}"))?;
    let n = model.n();
    let (mode, thrust, vecs, [thrust_field, vecs_field]) = match &sc.input {
        InputSpec::Wrench { thrust, moment } => (
            slung_dynamics::InputMode::Wrench,
            thrust,
            moment,
            ["input.wrench.thrust", "input.wrench.moment"],
        ),
        InputSpec::Rates { thrust, body_rates } => (
            slung_dynamics::InputMode::Rates,
            thrust,
            body_rates,
            ["input.rates.thrust", "input.rates.body_rates"],
        ),
    };
    if thrust.len() != n {
        bail!(
            "scenario field `{}`: expected {n} values (one per quad), got {}",
            thrust_field,
            thrust.len()
        );
    }
    if vecs.len() != n {
        bail!(
            "scenario field `{}`: expected {n} vectors (one per quad), got {}",
            vecs_field,
            vecs.len()
        );
    }
    let values = Input::pack(thrust, vecs);
    Input {
        mode,
        values: &values,
    }
    .validate(n)
    .map_err(|e| anyhow!("input: {e}"))?;
    if !(sc.dt.is_finite() && sc.dt > 0.0) {
        bail!("scenario field `dt`: must be > 0, got {}", sc.dt);
    }
    if !(sc.duration.is_finite() && sc.duration >= 0.0) {
        bail!(
            "scenario field `duration`: must be ≥ 0, got {}",
            sc.duration
        );
    }
    Ok(Loaded {
        model,
        state,
        values,
        mode,
        duration: sc.duration,
        dt: sc.dt,
        integrator: sc.integrator,
    })
}

fn csv_header(model: &Model) -> String {
    let mut h = String::from("t,x0,y0,z0,vx0,vy0,vz0,qw0,qx0,qy0,qz0,wx0,wy0,wz0");
    for i in 0..model.n() {
        let _ = write!(h, ",q{i}x,q{i}y,q{i}z,w{i}x,w{i}y,w{i}z");
    }
    for i in 0..model.n() {
        let _ = write!(h, ",R{i}w,R{i}x,R{i}y,R{i}z,W{i}x,W{i}y,W{i}z");
    }
    for i in 0..model.n() {
        let _ = write!(h, ",x{i},y{i},z{i}");
    }
    h.push_str(",energy\n");
    h
}

fn csv_row(out: &mut String, t: f64, model: &Model, state: &slung_dynamics::State) {
    let _ = write!(out, "{t}");
    for v in state.as_slice() {
        let _ = write!(out, ",{v}");
    }
    let view = state.view();
    for i in 0..model.n() {
        let p = view.quad_position(model, i);
        let _ = write!(out, ",{},{},{}", p.x, p.y, p.z);
    }
    let _ = writeln!(out, ",{}", view.energy(model));
}

/// Runs `slung sim`.
pub fn run(args: SimArgs) -> Result<()> {
    if args.every == 0 {
        bail!("--every must be ≥ 1");
    }
    let text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("reading {}", args.scenario.display()))?;
    let Loaded {
        model,
        mut state,
        values,
        mode,
        duration,
        dt,
        integrator,
    } = load(&text).with_context(|| format!("in {}", args.scenario.display()))?;
    let input = Input {
        mode,
        values: &values,
    };
    let steps = (duration / dt).round() as usize;
    let mut scratch = Scratch::new(&model);
    let mut csv = args.out.as_ref().map(|_| csv_header(&model));
    if let Some(c) = csv.as_mut() {
        csv_row(c, 0.0, &model, &state);
    }
    for k in 1..=steps {
        integrator.step(&model, state.as_mut_slice(), &input, dt, &mut scratch);
        if !state.view().is_finite() {
            bail!(
                "the state became non-finite at t = {} s (step {k}); try a smaller dt",
                k as f64 * dt
            );
        }
        if let Some(c) = csv.as_mut() {
            if k % args.every == 0 || k == steps {
                csv_row(c, k as f64 * dt, &model, &state);
            }
        }
    }
    let view = state.view();
    let out = SimOut {
        time: steps as f64 * dt,
        state: StateSpec::from_state(&state),
        quads: (0..model.n())
            .map(|i| QuadOut {
                position: view.quad_position(&model, i).to_array(),
                velocity: view.quad_velocity(&model, i).to_array(),
            })
            .collect(),
        energy: view.energy(&model),
    };
    if let (Some(path), Some(c)) = (&args.out, csv) {
        crate::write_atomic(path, c.as_bytes())?;
    }
    outln!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
