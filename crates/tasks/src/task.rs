//! A task: system + timing + observation + reward + terminations + start distribution.
//! Pure functions of (state, action); batching and auto-reset live in `slung-vecenv`.

use std::path::Path;

use glam::DVec3;
use slung_dynamics::{Input, Model, Scratch, StateRef};

use crate::config::{TaskConfig, TaskKindConfig};
use crate::terms::{self, Crash};
use crate::{hover, Rng, TaskError};

/// Built-in task names.
pub const BUILTIN_NAMES: [&str; 2] = ["hover1", "hover3"];

/// TOML text of a built-in task.
pub fn builtin_toml(name: &str) -> Option<&'static str> {
    match name {
        "hover1" => Some(include_str!("../configs/hover1.toml")),
        "hover3" => Some(include_str!("../configs/hover3.toml")),
        _ => None,
    }
}

/// Which start distribution `reset` draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResetMode {
    /// The training distribution (`[reset.train]`).
    Train,
    /// The evaluation distribution (`[reset.eval]`).
    Eval,
}

/// Why an episode ended early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Termination {
    /// The payload hit the ground, a wall or a gate.
    Crash(Crash),
    /// The state became non-finite or ran away.
    Diverged,
    /// The action contained NaN or infinity.
    InvalidAction,
}

/// Per-env episode bookkeeping (small, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeState {
    /// Control steps taken in this episode.
    pub steps: u32,
    /// Sum of rewards so far.
    pub ret: f64,
    /// Sum of each unweighted shaped reward term so far (first `term_names().len()` used).
    pub term_sums: [f64; 8],
}

/// Result of one control step of one env.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Reward of this step.
    pub reward: f64,
    /// Set when the episode ended by a terminal event.
    pub termination: Option<Termination>,
    /// True when the episode hit its time limit (and did not terminate).
    pub truncated: bool,
}

/// Per-thread work space of [`Task::step`].
#[derive(Debug, Clone)]
pub struct TaskScratch {
    /// Dynamics scratch.
    pub dynamics: Scratch,
    input: Vec<f64>,
}

/// A validated task, shared read-only by all envs.
#[derive(Debug, Clone)]
pub struct Task {
    config: TaskConfig,
    model: Model,
    toml: String,
    max_steps: u32,
}

impl Task {
    /// Validates a config into a task.
    pub fn new(config: TaskConfig) -> Result<Self, TaskError> {
        config.validate()?;
        let model = Model::new(&config.system.spec()?)?;
        let toml =
            toml::to_string(&config).map_err(|e| TaskError::invalid("config", e.to_string()))?;
        let max_steps = (config.sim.episode_seconds / config.sim.control_dt)
            .round()
            .max(1.0) as u32;
        Ok(Self {
            config,
            model,
            toml,
            max_steps,
        })
    }

    /// Parses and validates TOML text; `source_name` appears in error messages.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, TaskError> {
        let config: TaskConfig = toml::from_str(text).map_err(|e| TaskError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        Self::new(config)
    }

    /// Loads a task file.
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Self, TaskError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// A built-in task (`hover1`, `hover3`).
    ///
    /// ```
    /// let t = slung_tasks::Task::builtin("hover3").unwrap();
    /// assert_eq!((t.obs_dim(), t.act_dim()), (48, 12));
    /// ```
    pub fn builtin(name: &str) -> Result<Self, TaskError> {
        let text = builtin_toml(name).ok_or_else(|| TaskError::UnknownBuiltin(name.to_string()))?;
        Self::from_toml_str(text, &format!("<builtin {name}>"))
    }

    /// A built-in name or a path to a TOML file.
    pub fn resolve(name_or_path: &str) -> Result<Self, TaskError> {
        if builtin_toml(name_or_path).is_some() {
            Self::builtin(name_or_path)
        } else if name_or_path.ends_with(".toml") || Path::new(name_or_path).exists() {
            Self::from_toml_file(name_or_path)
        } else {
            Err(TaskError::UnknownBuiltin(name_or_path.to_string()))
        }
    }

    /// The configuration.
    pub fn config(&self) -> &TaskConfig {
        &self.config
    }
    /// The dynamics model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Task name.
    pub fn name(&self) -> &str {
        &self.config.name
    }
    /// The full configuration as TOML (all defaults filled in), for policy metadata.
    pub fn to_toml(&self) -> &str {
        &self.toml
    }
    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        match self.config.task {
            TaskKindConfig::Hover(_) => hover::obs_dim(self.model.n()),
        }
    }
    /// Action length, 4 n: per quad `[Ωx, Ωy, Ωz, thrust]` in [−1, 1].
    pub fn act_dim(&self) -> usize {
        4 * self.model.n()
    }
    /// Control period [s].
    pub fn control_dt(&self) -> f64 {
        self.config.sim.control_dt
    }
    /// Time limit in control steps.
    pub fn max_episode_steps(&self) -> u32 {
        self.max_steps
    }
    /// Length of the flat dynamics state.
    pub fn state_dim(&self) -> usize {
        self.model.layout().len()
    }
    /// Names of the shaped reward terms logged per episode.
    pub fn term_names(&self) -> &'static [&'static str] {
        match self.config.task {
            TaskKindConfig::Hover(_) => &hover::TERM_NAMES,
        }
    }
    /// Fresh per-thread work space.
    pub fn scratch(&self) -> TaskScratch {
        TaskScratch {
            dynamics: Scratch::new(&self.model),
            input: vec![0.0; 4 * self.model.n()],
        }
    }

    /// Draws a start state into `state` and clears the episode bookkeeping.
    pub fn reset(&self, mode: ResetMode, rng: &mut Rng, state: &mut [f64], ep: &mut EpisodeState) {
        *ep = EpisodeState::default();
        let dist = match mode {
            ResetMode::Train => &self.config.reset.train,
            ResetMode::Eval => &self.config.reset.eval,
        };
        match &self.config.task {
            TaskKindConfig::Hover(h) => {
                hover::sample_start(dist, &self.model, DVec3::from_array(h.goal), rng, state)
            }
        }
    }

    /// Writes the observation of `state` into `out` (length [`Task::obs_dim`]). Non-finite
    /// values never leave this function (they are written as 0).
    pub fn observe(&self, state: &[f64], _ep: &EpisodeState, out: &mut [f32]) {
        let s = StateRef::new(state, self.model.layout());
        match &self.config.task {
            TaskKindConfig::Hover(h) => hover::observe(h, &self.model, &s, out),
        }
        for v in out.iter_mut() {
            if !v.is_finite() {
                *v = 0.0;
            }
        }
    }

    /// Maps a policy action in [−1, 1]^{4n} (clipped) to the `rates` input: body rates
    /// `a[0..3] · max_body_rate` [rad/s] and collective thrust `(a[3] + 1)/2 · 4 f_max` [N].
    pub fn action_to_input(&self, action: &[f32], input: &mut [f64]) {
        let act = &self.model.actuator;
        let fmax = 4.0 * act.max_motor_thrust;
        for i in 0..self.model.n() {
            let a = &action[4 * i..4 * i + 4];
            let c = |v: f32| f64::from(v).clamp(-1.0, 1.0);
            input[4 * i] = 0.5 * (c(a[3]) + 1.0) * fmax;
            input[4 * i + 1] = c(a[0]) * act.max_body_rate.x;
            input[4 * i + 2] = c(a[1]) * act.max_body_rate.y;
            input[4 * i + 3] = c(a[2]) * act.max_body_rate.z;
        }
    }

    /// Advances one env by one control step under `action` (length 4 n): maps it, integrates
    /// `substeps` dynamics steps (stopping at a crash), scores the result.
    pub fn step(
        &self,
        state: &mut [f64],
        ep: &mut EpisodeState,
        action: &[f32],
        scratch: &mut TaskScratch,
    ) -> StepOutcome {
        ep.steps += 1;
        let truncated = ep.steps >= self.max_steps;
        if action.iter().any(|a| !a.is_finite()) {
            return StepOutcome {
                reward: 0.0,
                termination: Some(Termination::InvalidAction),
                truncated: false,
            };
        }
        self.action_to_input(action, &mut scratch.input);
        let sim = &self.config.sim;
        let h = sim.control_dt / f64::from(sim.substeps);
        let layout = self.model.layout();
        let mut termination = None;
        for _ in 0..sim.substeps {
            sim.integrator.step(
                &self.model,
                state,
                &Input::rates(&scratch.input),
                h,
                &mut scratch.dynamics,
            );
            let s = StateRef::new(state, layout);
            if terms::diverged(&self.model, &s) {
                termination = Some(Termination::Diverged);
                break;
            }
            if let Some(c) = terms::arena_crash(&self.config.arena, &s) {
                termination = Some(Termination::Crash(c));
                break;
            }
        }
        let s = StateRef::new(state, layout);
        let reward = match termination {
            Some(Termination::Diverged) => 0.0,
            Some(Termination::Crash(c)) => {
                -(self.config.reward.crash_per_mps * c.impact_speed + self.config.reward.crash_base)
            }
            _ => match &self.config.task {
                TaskKindConfig::Hover(hc) => {
                    let t = hover::reward_terms(hc, &self.model, &s);
                    let w = hover::weights(&self.config.reward);
                    for k in 0..t.len() {
                        ep.term_sums[k] += t[k];
                    }
                    t.iter().zip(&w).map(|(a, b)| a * b).sum()
                }
            },
        };
        ep.ret += reward;
        StepOutcome {
            reward,
            termination,
            truncated: truncated && termination.is_none(),
        }
    }
}
