//! The race task (seed §2.2.2): fly the payload through the gates of a track, in order, fast.
//!
//! - [`config`]: `[task.race]` and the race terms of `[reward]`;
//! - [`track`]: tracks (gates, start pose, arena) and the gate crossing test;
//! - [`observe`]: the observation (gate corners ahead, payload velocity, quad blocks);
//! - [`start`]: the nominal start, demonstration starts and the start disturbance;
//! - [`progress`]: gate passage, lap timing and the progress measure, per substep;
//! - [`reference`]: an optional reference line and its distance index;
//! - [`contacts`]: quad–gate and quad–quad contacts counted for reports;
//! - [`safety`]: the gate-safety term (a margin to the frames near a gate's plane);
//! - [`task`]: the validated race task that [`crate::Task`] dispatches to.
//!
//! Reward per control step: `progress · (d_prev − d_now)` (distance of the payload to the next
//! gate's centre, or with `progress_to = "opening"` to the nearest point of its opening; across a
//! gate passage the two halves are measured to the old and the new gate, and with
//! `progress_at_passage = "continuous"` the change of target is credited too, so that every lap
//! is worth the same progress whatever the line: see [`ProgressAtPassage`]),
//! `+ gate_bonus` per gate, `+ lap_bonus` per lap, `− body_rate_penalty · mean ‖Ω_i‖`,
//! `− gate_safety ·` the gate-safety violation ([`safety`]), with a
//! `[task.race.reference]` line `− weight · max(0, distance to the line − tube_m)`, the shared
//! physical-flight penalties ([`crate::config::PhysicalReward`]), and on a
//! crash (ground, walls, gate frame) `−(crash_per_mps · impact speed + crash_base)`. Only the
//! payload's contacts are penalized; quad–quad proximity and quad–gate-frame crossings are
//! counted in [`RaceEpisode`] for reports.

pub mod config;
pub mod contacts;
pub mod observe;
pub mod progress;
pub mod reference;
pub mod safety;
pub mod start;
pub mod task;
pub mod track;

pub use config::{
    CurriculumConfig, DistributedInitConfig, ProgressAtPassage, ProgressTarget, RaceConfig,
    RaceReward, RaceStartConfig, RaceTaskConfig, TrackChoice,
};
pub use contacts::{quad_gate_contacts, quads_too_close};
pub use observe::{obs_dim, obs_dim_gates, observe};
pub use progress::{
    gate_event, gate_event_with_margin, GateEvent, RaceEpisode, StepProgress, SubstepTime,
};
pub use reference::{ReferenceConfig, ReferenceIndex};
pub use start::{demo_start, disturb, nominal_start, DemoStart, DemoState, Disturbance};
pub use task::RaceTask;
pub use track::{Crossing, Gate, GateDefaults, GateSpec, StartPose, Track, TrackSpec};
