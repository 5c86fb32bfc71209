//! Recording an eval for its report: one [`Sample`] per control step of every episode, the
//! gate passages, and the scene (track, goal, model limits) the figures and the replay draw.
//!
//! Sample `k` of an episode is the state at `t_k = k · dt` [s] together with the policy's
//! action `a_k` at that state and what it maps to: the command held over `[t_k, t_k + dt)`,
//! the collective thrust the rate controller and motor limits apply at `t_k` under it, and the
//! link tensions at `t_k` under it. The last sample is the state the episode ended in (time
//! limit or crash); its action is what the policy would command there, never flown.
//! Recording only reads the envs, so an eval with a report flies exactly as one without.

use glam::{DQuat, DVec3};
use slung_dynamics::{link_tensions, Input, Model, Scratch, StateRef};
use slung_tasks::Task;
use slung_vecenv::VecEnv;

/// Payload state at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadSample {
    /// Position x0 [m, world].
    pub position: DVec3,
    /// Velocity v0 [m/s, world].
    pub velocity: DVec3,
    /// Attitude R0 as a unit quaternion, payload body → world.
    pub attitude: DQuat,
    /// Angular velocity Omega0 [rad/s, payload body].
    pub body_rate: DVec3,
}

impl PayloadSample {
    /// The payload of state `s`.
    pub fn of(s: &StateRef<'_>) -> Self {
        Self {
            position: s.payload_position(),
            velocity: s.payload_velocity(),
            attitude: s.payload_attitude(),
            body_rate: s.payload_angular_velocity(),
        }
    }
}

/// One quadrotor and its link at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadSample {
    /// Position x_i [m, world].
    pub position: DVec3,
    /// Velocity [m/s, world].
    pub velocity: DVec3,
    /// Attitude R_i as a unit quaternion, quad body → world.
    pub attitude: DQuat,
    /// Actual body rates Omega_i [rad/s, quad body] (from the state).
    pub body_rate: DVec3,
    /// The policy's raw action `[Ωx, Ωy, Ωz, thrust]` [1] (nominally in [−1, 1]; clipped when
    /// mapped).
    pub action: [f32; 4],
    /// Commanded body rates [rad/s, quad body] the action maps to (within ±max body rate).
    pub commanded_body_rate: DVec3,
    /// Commanded collective thrust [N] the action maps to.
    pub commanded_thrust: f64,
    /// Collective thrust [N] actually applied at this sample: the rate controller's wrench
    /// after motor desaturation and the per-motor limits.
    pub thrust: f64,
    /// Force along the link [N]: positive pulls (taut), negative pushes (the rigid model
    /// allows both).
    pub tension: f64,
}

/// Everything recorded at one control step of one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Episode time t_k [s].
    pub time: f64,
    /// The payload.
    pub payload: PayloadSample,
    /// The quads, in model order.
    pub quads: Vec<QuadSample>,
    /// Race: index of the next gate to pass (0-based); 0 for hover.
    pub next_gate: u32,
    /// Race: gates passed so far in the episode; 0 for hover.
    pub gates_passed: u32,
}

/// A gate passage: the payload's centre crossed gate `gate` inside its opening.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GatePassage {
    /// End of the control step in which the passage was detected [s] (the crossing itself lies
    /// within the `dt` before).
    pub time_s: f64,
    /// Index of the gate passed (0-based, track order).
    pub gate: u32,
}

/// The samples of one episode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EpisodeTrace {
    /// Episode id (the env index in the eval, as in the summary's `per_episode`).
    pub episode: usize,
    /// One sample per control step, then the final state.
    pub samples: Vec<Sample>,
    /// Gate passages in order (race).
    pub passages: Vec<GatePassage>,
}

/// A gate as drawn: centre, axes, opening and frame border.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneGate {
    /// Centre of the opening [m, world].
    pub centre: DVec3,
    /// Passing direction (gate x axis, unit, world).
    pub normal: DVec3,
    /// Gate y axis (width direction, unit, world).
    pub across: DVec3,
    /// Gate z axis (height direction, unit, world).
    pub up: DVec3,
    /// Half width and half height of the opening [m].
    pub half: [f64; 2],
    /// Frame border width [m].
    pub frame: f64,
}

impl SceneGate {
    /// The opening's corners [m, world], in order around it.
    pub fn corners(&self, grow: f64) -> [DVec3; 4] {
        let y = self.across * (self.half[0] + grow);
        let z = self.up * (self.half[1] + grow);
        [
            self.centre + y + z,
            self.centre - y + z,
            self.centre - y - z,
            self.centre + y - z,
        ]
    }
}

/// What the figures and the replay need of the task besides the samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Task name.
    pub task: String,
    /// Track name (race), `None` for hover.
    pub track: Option<String>,
    /// Control period dt [s].
    pub dt: f64,
    /// Gates in order (empty for hover).
    pub gates: Vec<SceneGate>,
    /// Hover goal [m, world].
    pub goal: Option<DVec3>,
    /// Arena box lower and upper corner [m, world].
    pub arena: [[f64; 3]; 2],
    /// Link lengths l_i [m].
    pub link_lengths: Vec<f64>,
    /// Quad arm length (centre to motor) [m].
    pub arm_length: f64,
    /// Largest collective thrust of one quad [N] (4 motors at their limit, from the model).
    pub thrust_limit: f64,
    /// Limit of commanded body rates about body x, y, z [rad/s].
    pub max_body_rate: DVec3,
}

impl Scene {
    /// The scene of `task`.
    pub fn of(task: &Task) -> Self {
        let model = task.model();
        let gates = task
            .track()
            .map(|t| {
                t.gates
                    .iter()
                    .map(|g| SceneGate {
                        centre: g.centre,
                        normal: g.rotation.col(0),
                        across: g.rotation.col(1),
                        up: g.rotation.col(2),
                        half: g.half,
                        frame: g.frame,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let arena = task.config().arena;
        Self {
            task: task.name().to_string(),
            track: task.track().map(|t| t.spec.name.clone()),
            dt: task.control_dt(),
            gates,
            goal: task.hover_goal(),
            arena: [arena.min, arena.max],
            link_lengths: model.quads.iter().map(|q| q.link_length).collect(),
            arm_length: model.actuator.mixer.d * std::f64::consts::SQRT_2,
            thrust_limit: model.max_collective_thrust(),
            max_body_rate: model.actuator.max_body_rate,
        }
    }

    /// Number of quads n.
    pub fn n(&self) -> usize {
        self.link_lengths.len()
    }
}

/// Collects the samples of every episode while `drive` steps the envs.
#[derive(Debug)]
pub struct Recorder {
    model: Model,
    scratch: Scratch,
    input: Vec<f64>,
    traces: Vec<EpisodeTrace>,
    /// Episode ended at the last step: its final sample waits for the policy's next action.
    pending: Vec<bool>,
    /// Gates passed as last seen, per episode.
    seen_gates: Vec<u32>,
    scene: Scene,
}

impl Recorder {
    /// A recorder for the `episodes` envs of an eval of `task`.
    pub fn new(task: &Task, episodes: usize) -> Self {
        let model = task.model().clone();
        Self {
            scratch: Scratch::new(&model),
            input: vec![0.0; 4 * model.n()],
            traces: (0..episodes)
                .map(|episode| EpisodeTrace {
                    episode,
                    ..EpisodeTrace::default()
                })
                .collect(),
            pending: vec![false; episodes],
            seen_gates: vec![0; episodes],
            scene: Scene::of(task),
            model,
        }
    }

    /// Before a step under `actions` (all envs, `4 n` each): records the sample of every
    /// running env, and the final sample of each env that ended at the step before.
    pub fn before_step(&mut self, env: &VecEnv, actions: &[f32]) {
        for e in 0..self.traces.len() {
            if env.is_active(e) || std::mem::take(&mut self.pending[e]) {
                self.record(env, e, actions);
            }
        }
    }

    /// After a step: notes the gate passages of the envs that were running (`was_active`) and
    /// which of them ended.
    pub fn after_step(&mut self, env: &VecEnv, was_active: &[bool]) {
        for e in (0..self.traces.len()).filter(|&e| was_active[e]) {
            let ep = env.episode(e);
            let gates = self.scene.gates.len().max(1) as u32;
            let passed = ep.race.gates_passed;
            for k in self.seen_gates[e]..passed {
                // Gates are passed in order: the k-th passage is of gate k mod #gates.
                self.traces[e].passages.push(GatePassage {
                    time_s: ep.time,
                    gate: k % gates,
                });
            }
            self.seen_gates[e] = passed;
            if !env.is_active(e) {
                self.pending[e] = true;
            }
        }
    }

    /// After the last step, with the policy's actions at the final observations: records the
    /// final samples still due and returns the recording.
    pub fn finish(mut self, env: &VecEnv, actions: &[f32]) -> Recording {
        for e in 0..self.traces.len() {
            if std::mem::take(&mut self.pending[e]) {
                self.record(env, e, actions);
            }
        }
        Recording {
            scene: self.scene,
            episodes: self.traces,
        }
    }

    fn record(&mut self, env: &VecEnv, e: usize, actions: &[f32]) {
        let n = self.model.n();
        let action = &actions[4 * n * e..4 * n * (e + 1)];
        env.task().action_to_input(action, &mut self.input);
        let state = env.state(e);
        let s = StateRef::new(state, self.model.layout());
        let tensions = link_tensions(
            &self.model,
            state,
            &Input::rates(&self.input),
            &mut self.scratch,
        );
        let act = &self.model.actuator;
        let quads = (0..n)
            .map(|i| {
                let qp = &self.model.quads[i];
                let omega = s.quad_angular_velocity(i);
                let cmd = &self.input[4 * i..4 * i + 4];
                let rate_cmd = DVec3::new(cmd[1], cmd[2], cmd[3]);
                let (thrust, _) = act.rate_control(&qp.inertia, omega, cmd[0], rate_cmd);
                QuadSample {
                    position: s.quad_position(&self.model, i),
                    velocity: s.quad_velocity(&self.model, i),
                    attitude: s.quad_attitude(i),
                    body_rate: omega,
                    action: [
                        action[4 * i],
                        action[4 * i + 1],
                        action[4 * i + 2],
                        action[4 * i + 3],
                    ],
                    commanded_body_rate: rate_cmd.clamp(-act.max_body_rate, act.max_body_rate),
                    commanded_thrust: cmd[0],
                    thrust,
                    tension: tensions[i],
                }
            })
            .collect();
        let ep = env.episode(e);
        self.traces[e].samples.push(Sample {
            time: ep.time,
            payload: PayloadSample::of(&s),
            quads,
            next_gate: ep.race.next_gate,
            gates_passed: ep.race.gates_passed,
        });
    }
}

/// A whole eval's recording: the scene and one trace per episode (in episode order).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Task, track and model limits.
    pub scene: Scene,
    /// One trace per episode.
    pub episodes: Vec<EpisodeTrace>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use slung_tasks::ResetMode;

    /// Full thrust on every quad: the payload climbs out of the arena and the episode ends
    /// early. The trace holds one sample per step flown plus the final state; the recorded
    /// thrust is limited by the model's 4 motors, and sample 0 is the start state.
    #[test]
    fn one_sample_per_step_plus_the_final_state() {
        let mut env = crate::eval::test_env("hover1", 2);
        let layout = env.task().model().layout();
        let start = StateRef::new(env.state(1), layout).payload_position();
        let mut rec = Recorder::new(env.task(), 2);
        let mut actions = vec![0.0f32; 2 * env.act_dim()];
        for a in actions.chunks_mut(4) {
            a[3] = 1.0;
        }
        let max = env.task().max_episode_steps_for(ResetMode::Eval);
        for _ in 0..max {
            let was: Vec<bool> = (0..2).map(|e| env.is_active(e)).collect();
            rec.before_step(&env, &actions);
            env.step(&actions).unwrap();
            rec.after_step(&env, &was);
        }
        let dt = env.task().control_dt();
        let limit = env.task().model().max_collective_thrust();
        let steps: Vec<u32> = (0..2).map(|e| env.episode(e).steps).collect();
        let r = rec.finish(&env, &actions);
        assert_eq!(r.scene.thrust_limit, limit);
        assert_eq!(r.episodes[1].samples[0].payload.position, start);
        for (tr, &steps) in r.episodes.iter().zip(&steps) {
            assert!(steps < max, "full thrust should leave the arena early");
            assert_eq!(tr.samples.len(), steps as usize + 1);
            for (k, s) in tr.samples.iter().enumerate() {
                assert!((s.time - k as f64 * dt).abs() < 1e-9);
                let q = &s.quads[0];
                assert_eq!(q.commanded_thrust, limit);
                assert!(q.thrust <= limit + 1e-9 && q.thrust > 0.5 * limit);
                assert!(q.tension.is_finite());
            }
            assert!(tr.passages.is_empty());
        }
    }
}
