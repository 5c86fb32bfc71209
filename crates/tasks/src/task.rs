//! A task: system + timing + observation + reward + terminations + start distribution.
//! Pure functions of (state, action); batching, auto-reset and the cross-env training
//! strategies live in `slung-vecenv`.

use std::path::Path;

use glam::DVec3;
use slung_dynamics::{Input, Model, Scratch, StateRef};

use crate::config::{
    ProgressAtPassage, ProgressTarget, RaceConfig, TaskConfig, TaskKindConfig, TrackChoice,
};
use crate::race::{self, Disturbance, GateEvent};
use crate::terms::{self, Crash, CrashKind};
use crate::track::Track;
use crate::{hover, Rng, TaskError};

/// Built-in task names.
pub const BUILTIN_NAMES: [&str; 8] = [
    "hover1",
    "hover3",
    "race1",
    "race3",
    "race1_circle",
    "race3_circle",
    "race1_figure8",
    "race3_figure8",
];

/// TOML text of a built-in task.
pub fn builtin_toml(name: &str) -> Option<&'static str> {
    match name {
        "hover1" => Some(include_str!("../configs/hover1.toml")),
        "hover3" => Some(include_str!("../configs/hover3.toml")),
        "race1" => Some(include_str!("../configs/race1.toml")),
        "race3" => Some(include_str!("../configs/race3.toml")),
        "race1_circle" => Some(include_str!("../configs/race1_circle.toml")),
        "race3_circle" => Some(include_str!("../configs/race3_circle.toml")),
        "race1_figure8" => Some(include_str!("../configs/race1_figure8.toml")),
        "race3_figure8" => Some(include_str!("../configs/race3_figure8.toml")),
        _ => None,
    }
}

/// Which start distribution `reset` draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResetMode {
    /// The training distribution (`[reset.train]`; race: curriculum and distributed init).
    Train,
    /// The evaluation distribution (`[reset.eval]`; race: the start pose).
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

/// Capacity of [`EpisodeState::previous_action`]: actions of up to 8 quads.
pub const PREVIOUS_ACTION_MAX: usize = 32;

/// Per-env episode bookkeeping (small, `Copy`). Times are in seconds since the episode start;
/// NaN where not yet reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeState {
    /// Control steps taken in this episode.
    pub steps: u32,
    /// Time limit of this episode in control steps (set at reset from the mode).
    pub max_steps: u32,
    /// Sum of rewards so far.
    pub ret: f64,
    /// Sum of each unweighted shaped reward term so far (first `term_names().len()` used).
    pub term_sums: [f64; 8],
    /// Race: index of the next gate to pass (the current segment).
    pub next_gate: u32,
    /// Race: gates passed in this episode.
    pub gates_passed: u32,
    /// Race: laps completed (last gate passed).
    pub laps: u32,
    /// Simulated time [s].
    pub time: f64,
    /// Race: time of the latest passage of the first gate [s].
    pub last_gate0_time: f64,
    /// Race: time at which the first lap from the start pose was completed [s].
    pub first_lap_time: f64,
    /// Race: latest flying lap time, first gate to first gate [s].
    pub last_flying_lap: f64,
    /// Race: number of flying laps completed.
    pub flying_laps: u32,
    /// Race: true when the episode began at the start pose (laps then count from rest).
    pub from_start: bool,
    /// Largest payload speed seen [m/s].
    pub max_speed: f64,
    /// Race: control steps with two quads closer than `proximity_m`.
    pub proximity_events: u32,
    /// Race: quad crossings of a gate frame border.
    pub quad_gate_contacts: u32,
    /// True for episodes started by a training reset (training-only margins apply).
    pub training: bool,
    /// The action of the latest control step as applied (clipped to [−1, 1]; first 4 n
    /// used), zeros at the episode's start; observed with `[observation] previous_action`.
    pub previous_action: [f32; PREVIOUS_ACTION_MAX],
}

impl Default for EpisodeState {
    fn default() -> Self {
        Self {
            steps: 0,
            max_steps: u32::MAX,
            ret: 0.0,
            term_sums: [0.0; 8],
            next_gate: 0,
            gates_passed: 0,
            laps: 0,
            time: 0.0,
            last_gate0_time: f64::NAN,
            first_lap_time: f64::NAN,
            last_flying_lap: f64::NAN,
            flying_laps: 0,
            from_start: true,
            max_speed: 0.0,
            proximity_events: 0,
            quad_gate_contacts: 0,
            training: false,
            previous_action: [0.0; PREVIOUS_ACTION_MAX],
        }
    }
}

/// Cross-env inputs to a training reset, provided by the vectorized env.
#[derive(Debug, Clone, Copy, Default)]
pub struct ResetContext<'a> {
    /// Curriculum level in [0, 1] (race, training; ignored when the curriculum is off).
    pub curriculum_level: f64,
    /// Saved states of the segment to restart in (distributed initialization): flat states,
    /// each `state_dim` long, and the segment (next gate) they belong to.
    pub saved: Option<(&'a [f64], u32)>,
    /// Demonstration starts and the fraction of training resets drawn from them (race; see
    /// [`crate::race::DemoStart`]). A training reset draws a demo start first with this
    /// probability; otherwise it proceeds as without demos (distributed init or the nominal
    /// start). At fraction 0 it draws exactly what it draws without demos.
    pub demo: Option<(&'a [race::DemoStart], f64)>,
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
    quads_before: Vec<DVec3>,
    quads_after: Vec<DVec3>,
}

#[derive(Debug, Clone)]
enum Kind {
    Hover(crate::config::HoverConfig),
    Race(Box<(RaceConfig, Track, Option<race::ReferenceIndex>)>),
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
}

impl Task {
    /// Validates a config into a task. A race track given by name or path is read and stored
    /// inline, and the track's arena replaces `[arena]`.
    pub fn new(mut config: TaskConfig) -> Result<Self, TaskError> {
        let kind = match &mut config.task {
            TaskKindConfig::Hover(h) => Kind::Hover(*h),
            TaskKindConfig::Race(r) => {
                let track = match &r.track {
                    TrackChoice::Name(name) => Track::resolve(name)?,
                    TrackChoice::Inline(spec) => Track::new((**spec).clone())?,
                };
                r.track = TrackChoice::Inline(Box::new(track.spec.clone()));
                config.arena = track.spec.arena;
                Kind::Race(Box::new((
                    r.clone(),
                    track,
                    r.reference.as_ref().map(race::ReferenceIndex::new),
                )))
            }
        };
        config.validate()?;
        let model = Model::new(&config.system.spec()?)?;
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
        Ok(Self {
            config,
            model,
            kind,
            toml,
            max_steps,
            eval_max_steps,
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

    /// A built-in task (see [`BUILTIN_NAMES`]).
    ///
    /// ```
    /// let t = slung_tasks::Task::builtin("hover3").unwrap();
    /// assert_eq!((t.obs_dim(), t.act_dim()), (48, 12));
    /// let r = slung_tasks::Task::builtin("race3").unwrap();
    /// assert_eq!((r.obs_dim(), r.act_dim()), (60, 12));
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
    /// The full configuration as TOML (all defaults filled in), for policy metadata.
    pub fn to_toml(&self) -> &str {
        &self.toml
    }
    /// The track of a race task.
    pub fn track(&self) -> Option<&Track> {
        match &self.kind {
            Kind::Race(b) => Some(&b.1),
            Kind::Hover(_) => None,
        }
    }
    /// The race parameters of a race task.
    pub fn race_config(&self) -> Option<&RaceConfig> {
        match &self.kind {
            Kind::Race(b) => Some(&b.0),
            Kind::Hover(_) => None,
        }
    }
    /// Hover goal [m, world] of a hover task.
    pub fn hover_goal(&self) -> Option<DVec3> {
        match &self.kind {
            Kind::Hover(h) => Some(DVec3::from_array(h.goal)),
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
            Kind::Race(b) => race::obs_dim_gates(self.model.n(), b.0.observe_gates),
        }
    }
    fn extra_obs_dim(&self) -> usize {
        if self.config.observation.previous_action {
            self.act_dim()
        } else {
            0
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
    /// Names of the shaped reward terms logged per episode.
    pub fn term_names(&self) -> &'static [&'static str] {
        match &self.kind {
            Kind::Hover(_) => &hover::TERM_NAMES,
            Kind::Race(b) if b.0.reference.is_some() => &["progress", "reference_excess"],
            Kind::Race(_) => &["progress"],
        }
    }
    /// Fresh per-thread work space.
    pub fn scratch(&self) -> TaskScratch {
        let n = self.model.n();
        TaskScratch {
            dynamics: Scratch::new(&self.model),
            input: vec![0.0; 4 * n],
            quads_before: vec![DVec3::ZERO; n],
            quads_after: vec![DVec3::ZERO; n],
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
                    ResetMode::Train => &self.config.reset.train,
                    ResetMode::Eval => &self.config.reset.eval,
                };
                hover::sample_start(dist, &self.model, DVec3::from_array(h.goal), rng, state);
            }
            Kind::Race(b) => {
                let (rc, track) = (&b.0, &b.1);
                let base = Disturbance {
                    position_m: rc.start.position_m,
                    velocity_mps: rc.start.velocity_mps,
                    angle_deg: rc.start.angle_deg,
                };
                let mut d = base;
                if mode == ResetMode::Train && rc.curriculum.enabled {
                    let c = &rc.curriculum;
                    let level = ctx.curriculum_level.clamp(0.0, 1.0);
                    d = d.plus(Disturbance {
                        position_m: level * c.position_m,
                        velocity_mps: level * c.velocity_mps,
                        angle_deg: level * c.angle_deg,
                    });
                }
                if let Some((demos, fraction)) = ctx.demo.filter(|(d, f)| !d.is_empty() && *f > 0.0)
                {
                    if mode == ResetMode::Train && rng.unit() < fraction {
                        let demo = &demos[rng.below(demos.len())];
                        race::demo_start(&rc.start, track, &self.model, demo, state);
                        ep.next_gate = demo.next_gate % track.len() as u32;
                        ep.from_start = false;
                        race::disturb(&self.model, d, rng, state);
                        return;
                    }
                }
                let sd = self.state_dim();
                let use_saved = mode == ResetMode::Train
                    && rc.distributed_init.enabled
                    && rng.unit() >= rc.distributed_init.start_fraction;
                match ctx.saved.filter(|(s, _)| use_saved && s.len() >= sd) {
                    Some((states, segment)) => {
                        let k = rng.below(states.len() / sd);
                        state.copy_from_slice(&states[k * sd..(k + 1) * sd]);
                        ep.next_gate = segment % track.len() as u32;
                        ep.from_start = false;
                    }
                    None => race::nominal_start(&rc.start, track, &self.model, state),
                }
                race::disturb(&self.model, d, rng, state);
            }
        }
    }

    /// Writes the observation of `state` into `out` (length [`Task::obs_dim`]). Non-finite
    /// values never leave this function (they are written as 0).
    pub fn observe(&self, state: &[f64], ep: &EpisodeState, out: &mut [f32]) {
        let s = StateRef::new(state, self.model.layout());
        let (own, extra) = out.split_at_mut(self.own_obs_dim());
        if self.config.observation.previous_action {
            extra[..self.act_dim()].copy_from_slice(&ep.previous_action[..self.act_dim()]);
        }
        let out = own;
        match &self.kind {
            Kind::Hover(h) => hover::observe(h, &self.model, &s, out),
            Kind::Race(b) => race::observe(
                &b.1,
                &self.model,
                &s,
                ep.next_gate as usize,
                b.0.observe_gates,
                out,
            ),
        }
        for v in out.iter_mut().chain(extra.iter_mut()) {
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
        for (p, a) in ep.previous_action[..m].iter_mut().zip(action) {
            *p = a.clamp(-1.0, 1.0);
        }
        let sim = &self.config.sim;
        let h = sim.control_dt / f64::from(sim.substeps);
        let layout = self.model.layout();
        let race = match &self.kind {
            Kind::Race(b) => Some((&b.0, &b.1)),
            Kind::Hover(_) => None,
        };
        let t0 = ep.time;
        let mut progress = 0.0;
        let mut bonus = 0.0;
        if race.is_some() {
            let s = StateRef::new(state, layout);
            for i in 0..self.model.n() {
                scratch.quads_before[i] = s.quad_position(&self.model, i);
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
            let b = s.payload_position();
            if let Some((rc, track)) = race {
                let target = ep.next_gate as usize;
                let margin = if ep.training {
                    rc.train_gate_margin_m
                } else {
                    0.0
                };
                let dist = |k: usize, p: DVec3| {
                    let gate = &track.gates[k];
                    match rc.progress_to {
                        ProgressTarget::Centre => (p - gate.centre).length(),
                        ProgressTarget::Opening => gate.distance_to_opening(p, margin),
                    }
                };
                match race::gate_event_with_margin(track, target, a, b, margin) {
                    GateEvent::Frame(p) => {
                        termination = Some(Termination::Crash(Crash {
                            kind: CrashKind::Gate,
                            position: p,
                            impact_speed: s.payload_velocity().length(),
                        }));
                        break;
                    }
                    GateEvent::Passed(frac) => {
                        let cross = a + frac * (b - a);
                        progress += dist(target, a) - dist(target, cross);
                        let t = t0 + (f64::from(sub) + frac) * h;
                        ep.gates_passed += 1;
                        bonus += self.config.reward.gate_bonus;
                        if target == 0 {
                            if ep.last_gate0_time.is_finite() {
                                ep.last_flying_lap = t - ep.last_gate0_time;
                                ep.flying_laps += 1;
                            }
                            ep.last_gate0_time = t;
                        }
                        if target + 1 == track.len() {
                            ep.laps += 1;
                            bonus += self.config.reward.lap_bonus;
                            if ep.laps == 1 && ep.from_start {
                                ep.first_lap_time = t;
                            }
                        }
                        ep.next_gate = ((target + 1) % track.len()) as u32;
                        let next = ep.next_gate as usize;
                        progress += match rc.progress_at_passage {
                            ProgressAtPassage::Restart => dist(next, cross) - dist(next, b),
                            ProgressAtPassage::Continuous => {
                                dist(target, cross) + dist(next, track.gates[target].centre)
                                    - dist(next, b)
                            }
                        };
                    }
                    GateEvent::None => progress += dist(target, a) - dist(target, b),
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
            Some(Termination::Crash(c)) => {
                bonus
                    - (self.config.reward.crash_per_mps * c.impact_speed
                        + self.config.reward.crash_base)
            }
            _ => match &self.kind {
                Kind::Hover(hc) => {
                    let t = hover::reward_terms(hc, &self.model, &s);
                    let w = hover::weights(&self.config.reward);
                    for k in 0..t.len() {
                        ep.term_sums[k] += t[k];
                    }
                    t.iter().zip(&w).map(|(a, b)| a * b).sum()
                }
                Kind::Race(b) => {
                    let (rc, track) = (&b.0, &b.1);
                    for i in 0..self.model.n() {
                        scratch.quads_after[i] = s.quad_position(&self.model, i);
                    }
                    ep.quad_gate_contacts += race::quad_gate_contacts(
                        track,
                        &scratch.quads_before,
                        &scratch.quads_after,
                    );
                    if race::quads_too_close(&self.model, &s, rc.proximity_m) {
                        ep.proximity_events += 1;
                    }
                    ep.term_sums[0] += progress;
                    let rates = (0..self.model.n())
                        .map(|i| s.quad_angular_velocity(i).length())
                        .sum::<f64>()
                        / self.model.n() as f64;
                    let off_line = match (&rc.reference, &b.2) {
                        (Some(rf), Some(index)) => {
                            let excess = index.excess(s.payload_position());
                            ep.term_sums[1] += excess;
                            rf.weight * excess
                        }
                        _ => 0.0,
                    };
                    self.config.reward.progress * progress + bonus
                        - self.config.reward.body_rate_penalty * rates
                        - off_line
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
