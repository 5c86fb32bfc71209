//! A task: system + timing + observation + reward + terminations + start distribution,
//! dispatching to its kind ([`crate::hover`], [`crate::race`]). Pure functions of (state,
//! action); batching, auto-reset and the cross-env training strategies live in `slung-vecenv`.

use std::path::Path;

use glam::DVec3;
use slung_dynamics::{link_tensions_into, Input, Model, Scratch, StateRef};

use crate::config::{PhysicalMeasure, TaskConfig, TaskKindConfig, TrackChoice};
use crate::episode::{
    EpisodeState, ResetContext, ResetMode, StepOutcome, Termination, PREVIOUS_ACTION_MAX,
};
use crate::hover::{self, HoverTaskConfig};
use crate::race::{self, RaceConfig, RaceTask, StepProgress, SubstepTime, Track};
use crate::registry::{self, builtin_toml};
use crate::terms;
use crate::{overlay, Rng, TaskError};

/// Per-thread work space of [`Task::step`].
#[derive(Debug, Clone)]
pub struct TaskScratch {
    /// Dynamics scratch.
    pub dynamics: Scratch,
    input: Vec<f64>,
    quads_before: Vec<DVec3>,
    quads_after: Vec<DVec3>,
    tensions: Vec<f64>,
}

#[derive(Debug, Clone)]
enum Kind {
    Hover(Box<HoverTaskConfig>),
    Race(Box<RaceTask>),
}

/// A validated task, shared read-only by all envs.
#[derive(Debug, Clone)]
pub struct Task {
    config: TaskConfig,
    model: Model,
    kind: Kind,
    toml: String,
    max_steps: u32,
    eval_max_steps: u32,
    term_names: Vec<&'static str>,
    physical_first: usize,
}

impl Task {
    /// Validates a config into a task. A race track given by name or path is read and stored
    /// inline, and the track's arena replaces `[arena]`.
    pub fn new(mut config: TaskConfig) -> Result<Self, TaskError> {
        let kind = match &mut config.task {
            TaskKindConfig::Hover(h) => Kind::Hover(Box::new(*h)),
            TaskKindConfig::Race(r) => {
                let track = match &r.race.track {
                    TrackChoice::Name(name) => registry::resolve_track(name)?,
                    TrackChoice::Inline(spec) => Track::new((**spec).clone())?,
                };
                r.race.track = TrackChoice::Inline(Box::new(track.spec.clone()));
                config.arena = track.spec.arena;
                Kind::Race(Box::new(RaceTask::new(r, track)))
            }
        };
        config.validate()?;
        let model = Model::new(&config.system.spec()?)?;
        let action_rate = matches!(&kind, Kind::Hover(h) if h.reward.action_rate > 0.0);
        let action_rate_penalty = config.physical.action_rate_penalty > 0.0;
        if (action_rate || action_rate_penalty) && 4 * model.n() > PREVIOUS_ACTION_MAX {
            let field = if action_rate {
                "reward.action_rate"
            } else {
                "reward.action_rate_penalty"
            };
            return Err(TaskError::invalid(
                field,
                format!(
                    "supports at most {} quads, the system has {}",
                    PREVIOUS_ACTION_MAX / 4,
                    model.n()
                ),
            ));
        }
        if config.observation.previous_action && 4 * model.n() > PREVIOUS_ACTION_MAX {
            return Err(TaskError::invalid(
                "observation.previous_action",
                format!(
                    "supports at most {} quads, the system has {}",
                    PREVIOUS_ACTION_MAX / 4,
                    model.n()
                ),
            ));
        }
        let toml =
            toml::to_string(&config).map_err(|e| TaskError::invalid("config", e.to_string()))?;
        let steps = |s: f64| (s / config.sim.control_dt).round().max(1.0) as u32;
        let max_steps = steps(config.sim.episode_seconds);
        let eval_max_steps = steps(
            config
                .sim
                .eval_episode_seconds
                .unwrap_or(config.sim.episode_seconds),
        );
        let mut term_names: Vec<&'static str> = match &kind {
            Kind::Hover(_) => hover::TERM_NAMES.to_vec(),
            Kind::Race(r) => r.term_names().to_vec(),
        };
        let physical_first = term_names.len();
        term_names.extend(config.physical.term_names());
        debug_assert!(term_names.len() <= crate::TermSums::MAX);
        Ok(Self {
            config,
            model,
            kind,
            toml,
            max_steps,
            eval_max_steps,
            term_names,
            physical_first,
        })
    }

    /// Parses and validates TOML text; `source_name` appears in error messages. An `extends`
    /// names a built-in or a path relative to the working directory.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, TaskError> {
        let table = overlay::load_text(text, source_name)?;
        Self::new(TaskConfig::from_table(table, source_name)?)
    }

    /// Loads a task file (an `extends` names a built-in or a path relative to the file).
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Self, TaskError> {
        let path = path.as_ref();
        let source = registry::Source::File(path.to_path_buf());
        let table = overlay::load(&source)?;
        Self::new(TaskConfig::from_table(table, &source.label())?)
    }

    /// A built-in task (see [`crate::BUILTIN_NAMES`]).
    ///
    /// ```
    /// let t = slung_tasks::Task::builtin("hover3").unwrap();
    /// assert_eq!((t.obs_dim(), t.act_dim()), (48, 12));
    /// let r = slung_tasks::Task::builtin("race3").unwrap();
    /// assert_eq!((r.obs_dim(), r.act_dim()), (60, 12));
    /// ```
    pub fn builtin(name: &str) -> Result<Self, TaskError> {
        if builtin_toml(name).is_none() {
            return Err(TaskError::UnknownBuiltin(name.to_string()));
        }
        registry::resolve_task(name, &[])
    }

    /// A built-in name or a path to a TOML file: [`crate::resolve_task`] without overrides.
    pub fn resolve(name_or_path: &str) -> Result<Self, TaskError> {
        registry::resolve_task(name_or_path, &[])
    }

    /// The configuration (race tracks inline, arena from the track).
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
    /// The full configuration as TOML (all defaults filled in, only the fields meaningful for
    /// the kind, no `extends`), for policy metadata.
    pub fn to_toml(&self) -> &str {
        &self.toml
    }
    /// The race part of a race task (parameters, track, reference line).
    pub fn race(&self) -> Option<&RaceTask> {
        match &self.kind {
            Kind::Race(r) => Some(r),
            Kind::Hover(_) => None,
        }
    }
    /// The track of a race task.
    pub fn track(&self) -> Option<&Track> {
        self.race().map(|r| &r.track)
    }
    /// The race parameters of a race task.
    pub fn race_config(&self) -> Option<&RaceConfig> {
        self.race().map(|r| &r.config)
    }
    /// Hover goal [m, world] of a hover task.
    pub fn hover_goal(&self) -> Option<DVec3> {
        match &self.kind {
            Kind::Hover(h) => Some(DVec3::from_array(h.hover.goal)),
            Kind::Race(_) => None,
        }
    }
    /// Observation length: the task's own layout, then the extra terms of `[observation]`.
    pub fn obs_dim(&self) -> usize {
        self.own_obs_dim() + self.extra_obs_dim()
    }
    /// Length of the task's own observation layout (hover or race), before the extra terms.
    pub fn own_obs_dim(&self) -> usize {
        match &self.kind {
            Kind::Hover(_) => hover::obs_dim(self.model.n()),
            Kind::Race(r) => race::obs_dim_gates(self.model.n(), r.config.observe_gates),
        }
    }
    fn extra_obs_dim(&self) -> usize {
        let o = &self.config.observation;
        let n = self.model.n();
        usize::from(o.previous_action) * self.act_dim() + usize::from(o.body_rates) * 3 * n
    }
    /// Action length, 4 n: per quad `[Ωx, Ωy, Ωz, thrust]` in [−1, 1].
    pub fn act_dim(&self) -> usize {
        4 * self.model.n()
    }
    /// Control period [s].
    pub fn control_dt(&self) -> f64 {
        self.config.sim.control_dt
    }
    /// Training time limit in control steps.
    pub fn max_episode_steps(&self) -> u32 {
        self.max_steps
    }
    /// Time limit for `mode` in control steps.
    pub fn max_episode_steps_for(&self, mode: ResetMode) -> u32 {
        match mode {
            ResetMode::Train => self.max_steps,
            ResetMode::Eval => self.eval_max_steps,
        }
    }
    /// Length of the flat dynamics state.
    pub fn state_dim(&self) -> usize {
        self.model.layout().len()
    }
    /// Names of the shaped reward terms logged per episode (the order of
    /// [`EpisodeState::terms`]): the kind's terms, then the physical-flight terms that are on
    /// ([`crate::config::PhysicalReward::term_names`]).
    pub fn term_names(&self) -> &[&'static str] {
        &self.term_names
    }
    /// Fresh per-thread work space.
    pub fn scratch(&self) -> TaskScratch {
        let n = self.model.n();
        TaskScratch {
            dynamics: Scratch::new(&self.model),
            input: vec![0.0; 4 * n],
            quads_before: vec![DVec3::ZERO; n],
            quads_after: vec![DVec3::ZERO; n],
            tensions: vec![0.0; n],
        }
    }

    /// Draws a start state into `state` and clears the episode bookkeeping (no cross-env
    /// context: no curriculum, no saved states).
    pub fn reset(&self, mode: ResetMode, rng: &mut Rng, state: &mut [f64], ep: &mut EpisodeState) {
        self.reset_with(mode, rng, state, ep, &ResetContext::default());
    }

    /// Draws a start state, using the training strategies' context when the task enables them.
    pub fn reset_with(
        &self,
        mode: ResetMode,
        rng: &mut Rng,
        state: &mut [f64],
        ep: &mut EpisodeState,
        ctx: &ResetContext<'_>,
    ) {
        *ep = EpisodeState {
            max_steps: self.max_episode_steps_for(mode),
            training: mode == ResetMode::Train,
            ..EpisodeState::default()
        };
        match &self.kind {
            Kind::Hover(h) => {
                let dist = match mode {
                    ResetMode::Train => &h.reset.train,
                    ResetMode::Eval => &h.reset.eval,
                };
                let goal = DVec3::from_array(h.hover.goal);
                hover::sample_start(dist, &self.model, goal, rng, state);
            }
            Kind::Race(r) => r.reset(&self.model, mode, rng, state, ep, ctx),
        }
    }

    /// Writes the observation of `state` into `out` (length [`Task::obs_dim`]). Non-finite
    /// values never leave this function (they are written as 0).
    pub fn observe(&self, state: &[f64], ep: &EpisodeState, out: &mut [f32]) {
        let s = StateRef::new(state, self.model.layout());
        let (own, extra) = out.split_at_mut(self.own_obs_dim());
        let mut at = 0;
        if self.config.observation.previous_action {
            extra[..self.act_dim()].copy_from_slice(&ep.previous_action[..self.act_dim()]);
            at = self.act_dim();
        }
        if self.config.observation.body_rates {
            for i in 0..self.model.n() {
                terms::put3(
                    &mut extra[at + 3 * i..at + 3 * i + 3],
                    s.quad_angular_velocity(i),
                );
            }
        }
        match &self.kind {
            Kind::Hover(h) => hover::observe(&h.hover, &self.model, &s, own),
            Kind::Race(r) => r.observe(&self.model, &s, ep, own),
        }
        for v in own.iter_mut().chain(extra.iter_mut()) {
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
    /// `substeps` dynamics steps (stopping at a crash or divergence), lets the kind score each
    /// substep's payload path (race: gate passages, progress, gate-frame crashes), checks the
    /// arena, and scores the result (a crash: the kind's bonuses so far minus the crash
    /// penalty; otherwise the kind's reward), minus the physical-flight penalties when they are
    /// on (link tensions measured after each substep: [`crate::config::PhysicalReward`]).
    pub fn step(
        &self,
        state: &mut [f64],
        ep: &mut EpisodeState,
        action: &[f32],
        scratch: &mut TaskScratch,
    ) -> StepOutcome {
        ep.steps += 1;
        let truncated = ep.steps >= ep.max_steps;
        if action.iter().any(|a| !a.is_finite()) {
            return StepOutcome {
                reward: 0.0,
                termination: Some(Termination::InvalidAction),
                truncated: false,
            };
        }
        self.action_to_input(action, &mut scratch.input);
        let m = action.len().min(PREVIOUS_ACTION_MAX);
        // Before `previous_action` takes this step's action (4 n ≤ PREVIOUS_ACTION_MAX when the
        // hover `action_rate` weight is on: checked in `Task::new`); only hover scores it.
        let action_change = match self.kind {
            Kind::Hover(_) => terms::action_change_reward(&ep.previous_action[..m], &action[..m]),
            Kind::Race(_) => 0.0,
        };
        let physical = &self.config.physical;
        let mut measure = PhysicalMeasure::default();
        if physical.action_rate_penalty > 0.0 && ep.steps > 1 {
            measure.action_change = terms::action_change_sq(&ep.previous_action[..m], &action[..m]);
        }
        for (p, a) in ep.previous_action[..m].iter_mut().zip(action) {
            *p = a.clamp(-1.0, 1.0);
        }
        let sim = &self.config.sim;
        let h = sim.control_dt / f64::from(sim.substeps);
        let layout = self.model.layout();
        let t0 = ep.time;
        let mut acc = StepProgress::default();
        if self.race().is_some() {
            let s = StateRef::new(state, layout);
            for (i, q) in scratch.quads_before.iter_mut().enumerate() {
                *q = s.quad_position(&self.model, i);
            }
        }
        let mut termination = None;
        for sub in 0..sim.substeps {
            let a = StateRef::new(state, layout).payload_position();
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
            if physical.needs_tensions() {
                let input = Input::rates(&scratch.input);
                link_tensions_into(
                    &self.model,
                    state,
                    &input,
                    &mut scratch.dynamics,
                    &mut scratch.tensions,
                );
                measure.add_tensions(
                    &scratch.tensions,
                    physical.link_tension_floor_n,
                    physical.link_tension_bound_n,
                );
            }
            if let Some(r) = self.race() {
                let b = s.payload_position();
                let time = SubstepTime { t0, index: sub, h };
                if let Some(c) = race::progress::substep(r, ep, &mut acc, a, b, &s, time) {
                    termination = Some(Termination::Crash(c));
                    break;
                }
            }
            if let Some(c) = terms::arena_crash(&self.config.arena, &s) {
                termination = Some(Termination::Crash(c));
                break;
            }
        }
        ep.time = t0 + sim.control_dt;
        let s = StateRef::new(state, layout);
        if termination != Some(Termination::Diverged) {
            ep.max_speed = ep.max_speed.max(s.payload_velocity().length());
        }
        let reward = match termination {
            Some(Termination::Diverged) => 0.0,
            Some(Termination::Crash(c)) => acc.bonus - self.config.crash.penalty(c.impact_speed),
            _ => match &self.kind {
                Kind::Hover(hc) => hover::reward::reward(
                    &hc.hover,
                    &hc.reward,
                    &self.model,
                    &s,
                    action_change,
                    &mut ep.terms,
                ),
                Kind::Race(r) => r.reward(
                    &self.model,
                    &s,
                    &acc,
                    ep,
                    &scratch.quads_before,
                    &mut scratch.quads_after,
                ),
            },
        };
        let reward = if physical.is_off() || termination == Some(Termination::Diverged) {
            reward
        } else {
            let first = self.physical_first;
            let terms = &mut ep.terms;
            reward - physical.penalty(&measure, |k, v| terms.add(first + k, v))
        };
        ep.ret += reward;
        StepOutcome {
            reward,
            termination,
            truncated: truncated && termination.is_none(),
        }
    }
}
