//! Task configuration: TOML with `deny_unknown_fields`, validated once when loaded.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use slung_dynamics::{presets, Integrator, SystemSpec};

use crate::track::TrackSpec;
use crate::TaskError;

/// A value written either as a name (a preset, a built-in or a file path) or as an inline table.
///
/// Serializes back to the same form; a table that does not parse reports which kind of table
/// it was (`system: …`, `track: …`).
#[derive(Debug, Clone, PartialEq)]
pub enum NameOr<T> {
    /// A name to resolve.
    Name(String),
    /// An inline table.
    Inline(Box<T>),
}

/// Label used in errors for an inline table of this type.
pub trait InlineLabel {
    /// E.g. `"system"`.
    const LABEL: &'static str;
}

impl InlineLabel for SystemSpec {
    const LABEL: &'static str = "system";
}

impl InlineLabel for TrackSpec {
    const LABEL: &'static str = "track";
}

impl<T: Serialize> Serialize for NameOr<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            NameOr::Name(name) => s.serialize_str(name),
            NameOr::Inline(v) => v.serialize(s),
        }
    }
}

impl<'de, T: serde::de::DeserializeOwned + InlineLabel> Deserialize<'de> for NameOr<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(s) => Ok(NameOr::Name(s)),
            other => T::deserialize(other)
                .map(|v| NameOr::Inline(Box::new(v)))
                .map_err(|e| D::Error::custom(format!("{}: {e}", T::LABEL))),
        }
    }
}

/// The system flown: a preset name (`"hover3"`, one of [`slung_dynamics::presets::NAMES`]) or a
/// full [`SystemSpec`] table.
pub type SystemChoice = NameOr<SystemSpec>;

impl SystemChoice {
    /// The system spec this choice names.
    pub fn spec(&self) -> Result<SystemSpec, TaskError> {
        match self {
            NameOr::Name(name) => {
                presets::by_name(name).map_err(|e| TaskError::invalid("system", e.to_string()))
            }
            NameOr::Inline(s) => Ok((**s).clone()),
        }
    }
}

/// Simulation timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// Policy (control) period [s]. Default 0.02 (50 Hz).
    #[serde(default = "d_control_dt")]
    pub control_dt: f64,
    /// Integration steps per control step; the dynamics step is `control_dt / substeps`.
    /// Default 2 (10 ms RK4 steps).
    #[serde(default = "d_substeps")]
    pub substeps: u32,
    /// Integrator. Default RK4.
    #[serde(default)]
    pub integrator: Integrator,
    /// Episode length [s] (time limit → truncation). Default 8.
    #[serde(default = "d_episode")]
    pub episode_seconds: f64,
    /// Episode length of evaluation episodes [s]; default `episode_seconds`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_episode_seconds: Option<f64>,
}

fn d_control_dt() -> f64 {
    0.02
}
fn d_substeps() -> u32 {
    2
}
fn d_episode() -> f64 {
    8.0
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            control_dt: d_control_dt(),
            substeps: d_substeps(),
            integrator: Integrator::Rk4,
            episode_seconds: d_episode(),
            eval_episode_seconds: None,
        }
    }
}

/// Axis-aligned arena box [m, world]; the payload leaving it is a crash (walls, ground at `min.z`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaConfig {
    /// Lower corner [m]; `min[2]` is the ground height.
    pub min: [f64; 3],
    /// Upper corner [m].
    pub max: [f64; 3],
}

impl ArenaConfig {
    /// Checks finite bounds with `min < max` on every axis.
    pub fn validate(&self) -> Result<(), TaskError> {
        for k in 0..3 {
            let (lo, hi) = (self.min[k], self.max[k]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(TaskError::invalid(
                    format!("arena.min[{k}]"),
                    format!("need finite min < max, got {lo} and {hi}"),
                ));
            }
        }
        Ok(())
    }

    /// True when `p` [m] is strictly inside.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|k| p[k] > self.min[k] && p[k] < self.max[k])
    }
}

impl Default for ArenaConfig {
    fn default() -> Self {
        Self {
            min: [-10.0, -10.0, 0.0],
            max: [10.0, 10.0, 12.0],
        }
    }
}

/// Hover task parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoverConfig {
    /// Goal position of the payload [m, world]. Default [0, 0, 5] (the seed's).
    #[serde(default = "d_goal")]
    pub goal: [f64; 3],
}

fn d_goal() -> [f64; 3] {
    [0.0, 0.0, 5.0]
}

/// The track raced: a built-in name (`"split_s"`, `"circle"`, `"figure8"`), a path to a track
/// TOML file, or an inline track table. [`crate::Task::new`] resolves names and paths into the
/// inline form, so a task's TOML (and an exported policy's metadata) is self-contained.
pub type TrackChoice = NameOr<TrackSpec>;

/// Start states of race episodes: the payload at rest at the track's start, the quads in the
/// hover configuration (links hanging straight down for n = 1; for n > 1 a symmetric cone of
/// `cone_deg`), rotated to the start yaw; then perturbed by up to `position_m` (uniform cube),
/// `velocity_mps` (ball) and `angle_deg` (each link direction and quad attitude, random axis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RaceStartConfig {
    /// Cone angle of the hover configuration for n > 1 [deg]. Default 30.
    pub cone_deg: f64,
    /// Position perturbation [m]. Default 0.1.
    pub position_m: f64,
    /// Velocity perturbation [m/s]. Default 0.1.
    pub velocity_mps: f64,
    /// Angle perturbation of links and quads [deg]. Default 3.
    pub angle_deg: f64,
}

impl Default for RaceStartConfig {
    fn default() -> Self {
        Self {
            cone_deg: 30.0,
            position_m: 0.1,
            velocity_mps: 0.1,
            angle_deg: 3.0,
        }
    }
}

/// Distributed initialization (seed §2.2.3): during training, valid states reached along the
/// track are kept per segment (segment k = flying toward gate k); a reset starts from a saved
/// state of the segment where the agent last crashed with probability `1 − start_fraction`, else
/// from the start pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistributedInitConfig {
    /// Switch. Default off.
    pub enabled: bool,
    /// Share of resets from the start pose. Default 0.3.
    pub start_fraction: f64,
    /// States kept per segment (ring buffer). Default 128.
    pub states_per_segment: u32,
    /// Save a state every this many control steps of an env. Default 10.
    pub save_every: u32,
}

impl Default for DistributedInitConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            start_fraction: 0.3,
            states_per_segment: 128,
            save_every: 10,
        }
    }
}

/// Randomization curriculum (seed §2.2.3): at training resets an extra initial-state
/// disturbance of amplitude `level · (position_m, velocity_mps, angle_deg)` is applied, with
/// `level` growing linearly from `initial` to 1 over `ramp_steps` control steps per env.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurriculumConfig {
    /// Switch. Default off.
    pub enabled: bool,
    /// Level at the start of training, in [0, 1]. Default 0.
    pub initial: f64,
    /// Control steps per env over which the level reaches 1. Default 20000 (≈ 830 PPO
    /// iterations of 24 steps).
    pub ramp_steps: u64,
    /// Full-level position disturbance [m]. Default 1.
    pub position_m: f64,
    /// Full-level velocity disturbance [m/s]. Default 1.5.
    pub velocity_mps: f64,
    /// Full-level angle disturbance [deg]. Default 15.
    pub angle_deg: f64,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            initial: 0.0,
            ramp_steps: 20_000,
            position_m: 1.0,
            velocity_mps: 1.5,
            angle_deg: 15.0,
        }
    }
}

/// Race task parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RaceConfig {
    /// The track.
    pub track: TrackChoice,
    /// Start states.
    #[serde(default)]
    pub start: RaceStartConfig,
    /// Distributed initialization (training only).
    #[serde(default)]
    pub distributed_init: DistributedInitConfig,
    /// Randomization curriculum (training only).
    #[serde(default)]
    pub curriculum: CurriculumConfig,
    /// Quad–quad distance counted as a proximity event [m] (reported, not penalized). Default 0.4.
    #[serde(default = "d_proximity")]
    pub proximity_m: f64,
    /// Training only: gate openings count as this much smaller on every side [m] (crossing the
    /// band is a gate crash), so policies learn to keep clear of the frames. Eval always uses
    /// the real openings. Default 0.
    #[serde(default)]
    pub train_gate_margin_m: f64,
    /// What the progress reward measures the distance to: the next gate's centre (the seed's
    /// reward, default) or the nearest point of its opening.
    #[serde(default)]
    pub progress_to: ProgressTarget,
    /// What a gate passage credits: nothing beyond the distances on either side (the seed's
    /// reward, default), or the change of target, so that a lap is worth the same progress
    /// whatever the line (see [`ProgressAtPassage`]).
    #[serde(default)]
    pub progress_at_passage: ProgressAtPassage,
    /// How many gates ahead the observation shows, 1 to 4: the next gate (the seed's
    /// observation, default) and the gates after it, appended (see [`crate::race`]).
    #[serde(default = "d_observe_gates")]
    pub observe_gates: usize,
    /// A reference line to stay near (off by default; see [`ReferenceConfig`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceConfig>,
}

/// A reference line for the race reward (e.g. the point-mass minimum-time line of
/// `python -m slung_train.pointmass`, written by `python -m slung_train.reference`): every
/// control step costs `weight` per metre that the payload is farther than `tube_m` from the
/// nearest point of any of the polylines `lines`. The gate progress still drives the policy
/// forward; the tube pulls it onto the line's geometry (where to pass each gate, how tight to
/// turn) without prescribing speeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceConfig {
    /// Reward per control step per metre outside the tube (≥ 0).
    pub weight: f64,
    /// Tube radius around the line [m] (≥ 0): no cost inside it.
    pub tube_m: f64,
    /// Polylines of points [m, world], each with at least 2 points.
    pub lines: Vec<Vec<[f64; 3]>>,
}

impl ReferenceConfig {
    /// Distance [m] from `p` [m, world] to the nearest point of the lines, by brute force over
    /// every segment: the definition that [`crate::race::ReferenceIndex`] (what the reward
    /// uses) is tested against.
    pub fn distance(&self, p: glam::DVec3) -> f64 {
        let mut best = f64::INFINITY;
        for line in &self.lines {
            for w in line.windows(2) {
                let a = glam::DVec3::from_array(w[0]);
                let d = glam::DVec3::from_array(w[1]) - a;
                let len2 = d.length_squared();
                let t = if len2 > 0.0 {
                    ((p - a).dot(d) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                best = best.min((p - a - t * d).length_squared());
            }
        }
        best.sqrt()
    }
}

fn d_observe_gates() -> usize {
    1
}

/// The point of the next gate that the race progress reward measures the payload's distance to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProgressTarget {
    /// The centre of the opening (seed §2.2.2). Rewards heading for the centre.
    #[default]
    Centre,
    /// The nearest point of the opening rectangle in the gate plane, shrunk by the training
    /// margin in training episodes. Progress is zero for moving within the opening, so the
    /// reward does not pull the line towards the centre and a policy may cut corners.
    Opening,
}

/// How the race progress reward treats the switch of target when a gate is passed.
///
/// With `Restart` the distance is measured anew to the next gate: the step's progress is
/// `d_k(a) − d_k(x) + d_{k+1}(x) − d_{k+1}(b)` for a passage at `x` between the substep states
/// `a` and `b`. Summed over a lap this is `Σ_k d_{k+1}(x_k)`, the distance from each crossing point
/// to the next gate's target, so a line that crosses each gate far from the next one earns more
/// (for instance the split-S crossed high then low). With `Continuous` the step's progress is
/// `d_k(a) + ℓ_k − d_{k+1}(b)` with the fixed length `ℓ_k = d_{k+1}(c_k)` from gate k's centre
/// `c_k` to the next target: progress is then the difference of the potential
/// `Φ = −d_next(p) − Σ ℓ over the gates left`, every lap is worth `Σ_k ℓ_k` whatever the line, and
/// crossing a gate nearer the next one is credited at the passage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProgressAtPassage {
    /// Measure anew from the crossing point (seed §2.2.2, default).
    #[default]
    Restart,
    /// Credit the change of target against the fixed centre-to-target length: a potential.
    Continuous,
}

fn d_proximity() -> f64 {
    0.4
}

/// Which task, with its own parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum TaskKindConfig {
    /// Bring the payload to a goal and hover there.
    Hover(HoverConfig),
    /// Race the payload through the gates of a track.
    Race(RaceConfig),
}

/// Reward weights. Hover: each shaped term is `weight · exp(−‖x‖)` (seed §2.2.1); quad terms
/// are averaged over quads so the scale does not grow with n. Race: `progress` per metre of gate
/// progress, `gate_bonus` per gate passed, `lap_bonus` per lap. Both: a crash costs
/// `crash_per_mps · impact speed [m/s] + crash_base`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Payload position error ‖x0 − goal‖ [m]. Default 1.0.
    pub position: f64,
    /// Payload speed ‖v0‖ [m/s]. Default 0.5.
    pub velocity: f64,
    /// Quad attitude as Euler angles ‖(roll, pitch, yaw)‖ [rad]. Default 0.25.
    pub attitude: f64,
    /// Quad body rates ‖Ω_i‖ [rad/s]. Default 0.1.
    pub body_rate: f64,
    /// Quad velocities ‖v_i‖ [m/s]. Default 0.25.
    pub quad_velocity: f64,
    /// Crash penalty per m/s of payload impact speed. Default 10.
    pub crash_per_mps: f64,
    /// Constant crash penalty. Default 0.
    pub crash_base: f64,
    /// Race: reward per metre of progress toward the next gate (its centre, or its opening: see
    /// [`RaceConfig::progress_to`]). Default 1.
    pub progress: f64,
    /// Race: bonus per gate passed. Default 0.
    pub gate_bonus: f64,
    /// Race: bonus per completed lap. Default 10.
    pub lap_bonus: f64,
    /// Race: penalty per (rad/s) of quad body rate, mean over quads, per step. Default 0.
    pub body_rate_penalty: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            position: 1.0,
            velocity: 0.5,
            attitude: 0.25,
            body_rate: 0.1,
            quad_velocity: 0.25,
            crash_per_mps: 10.0,
            crash_base: 0.0,
            progress: 1.0,
            gate_bonus: 0.0,
            lap_bonus: 10.0,
            body_rate_penalty: 0.0,
        }
    }
}

/// Distribution of start states around the goal (hover).
///
/// Payload uniformly in a cube of half-width `position_range` around the goal, payload velocity
/// uniform in a ball of radius `max_speed`, each quad's velocity relative to the payload's
/// perpendicular to its link uniform in a ball of `max_speed` (so a quad may move at up to
/// √2 · `max_speed`). Links: for n = 1 within `single_link_tilt_deg` of hanging straight down
/// (uniform tilt, uniform azimuth); for n > 1 in a cone `cone_min_deg`…`cone_max_deg` from
/// vertical at evenly spaced azimuths (random common offset) each perturbed by up to
/// `azimuth_jitter_deg`. Quads tilted up to `quad_tilt_deg` about a random horizontal axis, yaw
/// within `±quad_yaw_deg`, body rates uniform in a ball of `quad_rate` [rad/s].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    /// Half-width of the payload position cube around the goal [m]. Default 2.
    pub position_range: f64,
    /// Largest payload speed and relative quad speed [m/s]. Default 0.5.
    pub max_speed: f64,
    /// Largest link tilt from vertical for n = 1 [deg]. Default 20.
    pub single_link_tilt_deg: f64,
    /// Smallest cone angle for n > 1 [deg]. Default 20.
    pub cone_min_deg: f64,
    /// Largest cone angle for n > 1 [deg]. Default 40.
    pub cone_max_deg: f64,
    /// Azimuth perturbation for n > 1 [deg]. Default 10.
    pub azimuth_jitter_deg: f64,
    /// Largest quad tilt [deg]. Default 10.
    pub quad_tilt_deg: f64,
    /// Largest quad yaw [deg]. Default 30.
    pub quad_yaw_deg: f64,
    /// Largest quad body rate [rad/s]. Default 0.5.
    pub quad_rate: f64,
}

impl Default for StartConfig {
    fn default() -> Self {
        Self {
            position_range: 2.0,
            max_speed: 0.5,
            single_link_tilt_deg: 20.0,
            cone_min_deg: 20.0,
            cone_max_deg: 40.0,
            azimuth_jitter_deg: 10.0,
            quad_tilt_deg: 10.0,
            quad_yaw_deg: 30.0,
            quad_rate: 0.5,
        }
    }
}

/// Start distributions for training and for evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ResetConfig {
    /// Used by `ResetMode::Train`.
    pub train: StartConfig,
    /// Used by `ResetMode::Eval` (what `slung eval` reports on).
    pub eval: StartConfig,
}

/// A whole task configuration, as written in TOML.
///
/// ```
/// let cfg: slung_tasks::TaskConfig = toml::from_str(r#"
///     name = "mine"
///     system = "hover1"
///     [task.hover]
///     goal = [0.0, 0.0, 4.0]
/// "#).unwrap();
/// assert_eq!(cfg.sim.substeps, 2);
/// assert!(toml::from_str::<slung_tasks::TaskConfig>("name = 'x'\nsystem = 'hover1'\ncolour = 1\n[task.hover]\n").is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// Task name (reported in logs and eval output).
    pub name: String,
    /// The system flown.
    pub system: SystemChoice,
    /// Timing.
    #[serde(default)]
    pub sim: SimConfig,
    /// Arena bounds.
    #[serde(default)]
    pub arena: ArenaConfig,
    /// Task kind and parameters.
    pub task: TaskKindConfig,
    /// Reward weights.
    #[serde(default)]
    pub reward: RewardConfig,
    /// Start distributions.
    #[serde(default)]
    pub reset: ResetConfig,
    /// Extra observation terms appended after the task's own layout (all off by default).
    #[serde(default, skip_serializing_if = "ObservationConfig::is_default")]
    pub observation: ObservationConfig,
}

/// Extra observation terms, appended after the task's own layout in the order of the fields
/// below. All are off by default, so a task without an `[observation]` table observes exactly
/// the seed's layout, and its TOML (and a policy's metadata) does not change.
///
/// ```
/// let t = slung_tasks::Task::from_toml_str(
///     &format!("{}\n[observation]\nprevious_action = true\n", slung_tasks::builtin_toml("race3").unwrap()),
///     "race3 + previous action",
/// ).unwrap();
/// assert_eq!(t.obs_dim(), 60 + 12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationConfig {
    /// Append the action of the previous control step as the env applied it (clipped to
    /// [−1, 1]; per quad `[Ωx, Ωy, Ωz, thrust]`, 4 n values), zeros at an episode's start.
    /// A sampling planner's or a smooth controller's command changes little from step to step,
    /// so this is what a policy needs to imitate one. At most
    /// [`crate::PREVIOUS_ACTION_MAX`]` / 4` quads. Default false.
    #[serde(default)]
    pub previous_action: bool,
}

impl ObservationConfig {
    /// True when every extra term is off (nothing is appended).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

fn finite_nonneg(field: &str, v: f64) -> Result<(), TaskError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(TaskError::invalid(
            field,
            format!("must be finite and ≥ 0, got {v}"),
        ))
    }
}

impl StartConfig {
    fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        let f = |n: &str| format!("{prefix}.{n}");
        finite_nonneg(&f("position_range"), self.position_range)?;
        finite_nonneg(&f("max_speed"), self.max_speed)?;
        finite_nonneg(&f("single_link_tilt_deg"), self.single_link_tilt_deg)?;
        finite_nonneg(&f("cone_min_deg"), self.cone_min_deg)?;
        finite_nonneg(&f("cone_max_deg"), self.cone_max_deg)?;
        finite_nonneg(&f("azimuth_jitter_deg"), self.azimuth_jitter_deg)?;
        finite_nonneg(&f("quad_tilt_deg"), self.quad_tilt_deg)?;
        finite_nonneg(&f("quad_yaw_deg"), self.quad_yaw_deg)?;
        finite_nonneg(&f("quad_rate"), self.quad_rate)?;
        if self.cone_min_deg > self.cone_max_deg
            || self.cone_max_deg >= 90.0
            || self.single_link_tilt_deg >= 90.0
        {
            return Err(TaskError::invalid(
                f("cone_max_deg"),
                "need cone_min_deg ≤ cone_max_deg < 90 and single_link_tilt_deg < 90",
            ));
        }
        Ok(())
    }
}

impl TaskConfig {
    /// Checks every value; errors name the field.
    pub fn validate(&self) -> Result<(), TaskError> {
        if self.name.trim().is_empty() {
            return Err(TaskError::invalid("name", "must not be empty"));
        }
        let s = &self.sim;
        if !(s.control_dt.is_finite() && s.control_dt > 0.0) {
            return Err(TaskError::invalid(
                "sim.control_dt",
                format!("must be > 0, got {}", s.control_dt),
            ));
        }
        if s.substeps == 0 {
            return Err(TaskError::invalid("sim.substeps", "must be ≥ 1"));
        }
        if !(s.episode_seconds.is_finite() && s.episode_seconds >= s.control_dt) {
            return Err(TaskError::invalid(
                "sim.episode_seconds",
                format!("must be ≥ control_dt, got {}", s.episode_seconds),
            ));
        }
        if let Some(e) = s.eval_episode_seconds {
            if !(e.is_finite() && e >= s.control_dt) {
                return Err(TaskError::invalid(
                    "sim.eval_episode_seconds",
                    format!("must be ≥ control_dt, got {e}"),
                ));
            }
        }
        self.arena.validate()?;
        let r = &self.reward;
        for (n, v) in [
            ("position", r.position),
            ("velocity", r.velocity),
            ("attitude", r.attitude),
            ("body_rate", r.body_rate),
            ("quad_velocity", r.quad_velocity),
            ("crash_per_mps", r.crash_per_mps),
            ("crash_base", r.crash_base),
            ("progress", r.progress),
            ("gate_bonus", r.gate_bonus),
            ("lap_bonus", r.lap_bonus),
            ("body_rate_penalty", r.body_rate_penalty),
            ("progress", r.progress),
            ("gate_bonus", r.gate_bonus),
            ("lap_bonus", r.lap_bonus),
            ("body_rate_penalty", r.body_rate_penalty),
        ] {
            finite_nonneg(&format!("reward.{n}"), v)?;
        }
        self.reset.train.validate("reset.train")?;
        self.reset.eval.validate("reset.eval")?;
        match &self.task {
            TaskKindConfig::Hover(h) => {
                for k in 0..3 {
                    let g = h.goal[k];
                    if !(g.is_finite() && g > self.arena.min[k] && g < self.arena.max[k]) {
                        return Err(TaskError::invalid(
                            format!("task.hover.goal[{k}]"),
                            format!("{g} is not inside the arena"),
                        ));
                    }
                }
            }
            TaskKindConfig::Race(r) => {
                let st = &r.start;
                for (n, v) in [
                    ("cone_deg", st.cone_deg),
                    ("position_m", st.position_m),
                    ("velocity_mps", st.velocity_mps),
                    ("angle_deg", st.angle_deg),
                ] {
                    finite_nonneg(&format!("task.race.start.{n}"), v)?;
                }
                if st.cone_deg >= 80.0 {
                    return Err(TaskError::invalid(
                        "task.race.start.cone_deg",
                        "must be < 80",
                    ));
                }
                let d = &r.distributed_init;
                if !(0.0..=1.0).contains(&d.start_fraction) {
                    return Err(TaskError::invalid(
                        "task.race.distributed_init.start_fraction",
                        "must be in [0, 1]",
                    ));
                }
                if d.states_per_segment == 0 || d.save_every == 0 {
                    return Err(TaskError::invalid(
                        "task.race.distributed_init.states_per_segment",
                        "states_per_segment and save_every must be ≥ 1",
                    ));
                }
                let c = &r.curriculum;
                if !(0.0..=1.0).contains(&c.initial) {
                    return Err(TaskError::invalid(
                        "task.race.curriculum.initial",
                        "must be in [0, 1]",
                    ));
                }
                if c.ramp_steps == 0 {
                    return Err(TaskError::invalid(
                        "task.race.curriculum.ramp_steps",
                        "must be ≥ 1",
                    ));
                }
                for (n, v) in [
                    ("position_m", c.position_m),
                    ("velocity_mps", c.velocity_mps),
                    ("angle_deg", c.angle_deg),
                ] {
                    finite_nonneg(&format!("task.race.curriculum.{n}"), v)?;
                }
                finite_nonneg("task.race.proximity_m", r.proximity_m)?;
                finite_nonneg("task.race.train_gate_margin_m", r.train_gate_margin_m)?;
                if !(1..=4).contains(&r.observe_gates) {
                    return Err(TaskError::invalid(
                        "task.race.observe_gates",
                        format!("must be 1 to 4, got {}", r.observe_gates),
                    ));
                }
                if let Some(rf) = &r.reference {
                    finite_nonneg("task.race.reference.weight", rf.weight)?;
                    finite_nonneg("task.race.reference.tube_m", rf.tube_m)?;
                    if rf.lines.is_empty() {
                        return Err(TaskError::invalid(
                            "task.race.reference.lines",
                            "must hold at least one line",
                        ));
                    }
                    for (k, line) in rf.lines.iter().enumerate() {
                        if line.len() < 2 {
                            return Err(TaskError::invalid(
                                format!("task.race.reference.lines[{k}]"),
                                format!("must have at least 2 points, has {}", line.len()),
                            ));
                        }
                        if let Some(j) = line.iter().position(|q| q.iter().any(|v| !v.is_finite()))
                        {
                            return Err(TaskError::invalid(
                                format!("task.race.reference.lines[{k}][{j}]"),
                                "must be finite",
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
