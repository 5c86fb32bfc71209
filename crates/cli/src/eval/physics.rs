//! The physics of an eval's flights, over every control step of every episode: the link
//! tensions, how often a link pushes, and the payload's acceleration (the JSON's
//! `link_tension_n`, `compressed_fraction`, `payload_accel_mps2`; a contract, `docs/report.md`).
//!
//! - Link tension `T_i` [N, positive pulls] at each step's start state under the action the
//!   policy commands there (the report's `trajectory.csv` column), every link of every step.
//! - A step is *compressed* when some link pushes there (`T_i < 0`): a rigid link can, a cable
//!   cannot.
//! - Payload acceleration [m/s²]: `‖v0(t + dt) − v0(t)‖ / dt` over each control step `dt`
//!   (steps that end the episode by a crash or divergence are left out: they stop mid-step).

use glam::DVec3;
use serde::Serialize;
use slung_dynamics::{link_tensions_into, Input, Model, Scratch, StateRef};
use slung_tasks::Task;
use slung_vecenv::VecEnv;

use super::stats::quantile_sorted;

/// Link tension over all links and steps [N].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct TensionStats {
    p50: Option<f64>,
    p99: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
    /// Link-step samples.
    count: usize,
}

/// Payload acceleration over all steps [m/s²].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct AccelStats {
    p50: Option<f64>,
    p99: Option<f64>,
    max: Option<f64>,
    /// Step samples.
    count: usize,
}

/// What the JSON summary adds of the flights' physics (flattened into it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct PhysicsSummary {
    /// Link tension [N] over every link and control step.
    link_tension_n: TensionStats,
    /// Fraction of control steps with at least one link pushing (`T_i < 0`).
    compressed_fraction: Option<f64>,
    /// Payload acceleration [m/s²] over every control step.
    payload_accel_mps2: AccelStats,
}

/// Collects the samples while an eval flies (it only reads the envs).
pub(super) struct PhysicsProbe {
    model: Model,
    dt: f64,
    input: Vec<f64>,
    scratch: Scratch,
    step_tensions: Vec<f64>,
    tensions: Vec<f64>,
    steps: usize,
    compressed_steps: usize,
    accel: Vec<f64>,
    velocity_before: Vec<DVec3>,
}

impl PhysicsProbe {
    /// A probe for `envs` envs of `task`.
    pub(super) fn new(task: &Task, envs: usize) -> Self {
        let model = task.model().clone();
        let n = model.n();
        Self {
            scratch: Scratch::new(&model),
            dt: task.control_dt(),
            input: vec![0.0; 4 * n],
            step_tensions: vec![0.0; n],
            tensions: Vec::new(),
            steps: 0,
            compressed_steps: 0,
            accel: Vec::new(),
            velocity_before: vec![DVec3::ZERO; envs],
            model,
        }
    }

    /// Before a step: the tensions at each active env's state under its action `actions`
    /// (all envs', `4 n` each) and the payload velocity the step starts from.
    pub(super) fn before_step(&mut self, env: &VecEnv, actions: &[f32]) {
        let a = 4 * self.model.n();
        for e in (0..env.num_envs()).filter(|&e| env.is_active(e)) {
            env.task()
                .action_to_input(&actions[a * e..a * (e + 1)], &mut self.input);
            let state = env.state(e);
            link_tensions_into(
                &self.model,
                state,
                &Input::rates(&self.input),
                &mut self.scratch,
                &mut self.step_tensions,
            );
            self.tensions.extend_from_slice(&self.step_tensions);
            self.steps += 1;
            if self.step_tensions.iter().any(|&t| t < 0.0) {
                self.compressed_steps += 1;
            }
            self.velocity_before[e] = StateRef::new(state, self.model.layout()).payload_velocity();
        }
    }

    /// After a step: the payload acceleration of each env that was active before it
    /// (`was_active`) and did not end it by a crash or divergence.
    pub(super) fn after_step(&mut self, env: &VecEnv, was_active: &[bool]) {
        for e in (0..env.num_envs()).filter(|&e| was_active[e]) {
            if env.finished(e).is_some_and(|f| f.termination.is_some()) {
                continue;
            }
            let v = StateRef::new(env.state(e), self.model.layout()).payload_velocity();
            self.accel
                .push((v - self.velocity_before[e]).length() / self.dt);
        }
    }

    /// The summary of everything collected.
    pub(super) fn summary(&self) -> PhysicsSummary {
        let sorted = |v: &[f64]| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            s
        };
        let q = |s: &[f64], p: f64| (!s.is_empty()).then(|| quantile_sorted(s, p));
        let t = sorted(&self.tensions);
        let a = sorted(&self.accel);
        PhysicsSummary {
            link_tension_n: TensionStats {
                p50: q(&t, 0.5),
                p99: q(&t, 0.99),
                min: t.first().copied(),
                max: t.last().copied(),
                count: t.len(),
            },
            compressed_fraction: (self.steps > 0)
                .then(|| self.compressed_steps as f64 / self.steps as f64),
            payload_accel_mps2: AccelStats {
                p50: q(&a, 0.5),
                p99: q(&a, 0.99),
                max: a.last().copied(),
                count: a.len(),
            },
        }
    }
}

impl PhysicsSummary {
    /// One line for the eval's printed summary.
    pub(super) fn line(&self) -> String {
        let f = |v: Option<f64>, d: usize| super::fmt_opt(v, d);
        let t = &self.link_tension_n;
        format!(
            "  link tension p50 {} N  p99 {}  min {}  max {}  pushing in {} of steps  payload accel p50 {} m/s²  p99 {}",
            f(t.p50, 1),
            f(t.p99, 1),
            f(t.min, 1),
            f(t.max, 1),
            f(self.compressed_fraction.map(|c| 100.0 * c), 2) + " %",
            f(self.payload_accel_mps2.p50, 1),
            f(self.payload_accel_mps2.p99, 1),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// race1 held at the hover thrust with no rates, from the eval start: the link carries
    /// about the payload's weight (m0 g = 4.9 N) and never pushes, and the probe counts one
    /// tension per link and step.
    #[test]
    fn a_hanging_payload_pulls_with_its_weight() {
        let mut env = super::super::test_env("race1", 2);
        let mut probe = PhysicsProbe::new(env.task(), 2);
        let hover =
            env.task().model().total_mass() * 9.81 / env.task().model().max_collective_thrust();
        let a = (2.0 * hover - 1.0) as f32;
        let actions = [0.0, 0.0, 0.0, a, 0.0, 0.0, 0.0, a];
        for _ in 0..20 {
            let was: Vec<bool> = (0..2).map(|e| env.is_active(e)).collect();
            probe.before_step(&env, &actions);
            env.step(&actions).unwrap();
            probe.after_step(&env, &was);
        }
        let s = probe.summary();
        assert_eq!(s.link_tension_n.count, 40);
        assert_eq!(s.payload_accel_mps2.count, 40);
        assert_eq!(s.compressed_fraction, Some(0.0));
        let p50 = s.link_tension_n.p50.unwrap();
        assert!((p50 - 0.5 * 9.81).abs() < 1.0, "{p50}");
        assert!(s.payload_accel_mps2.p99.unwrap() < 20.0, "{s:?}");
    }
}
