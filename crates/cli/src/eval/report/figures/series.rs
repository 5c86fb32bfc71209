//! The series the per-episode figures plot, taken from a trace once, so the figures and the
//! JSON sidecar (`figures.json` beside them) hold the very same numbers. Every number is
//! rounded as `trajectory.csv` rounds its quantity ([`Quantity`]), so a series that is a CSV
//! column equals that column exactly, and the derived ones (speed, distance to the goal) are
//! computed from the CSV's rounded values.

use glam::DVec3;
use serde::Serialize;

use super::super::precision::{rounded, Quantity};
use super::super::record::{EpisodeTrace, GatePassage, Scene};

/// What the per-episode figures plot, per control step (the trace's samples).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeSeries {
    /// Episode id (as in the summary's `per_episode`).
    pub episode: usize,
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Payload speed |v0| [m/s] of the CSV's (rounded) velocity, rounded as a velocity.
    pub payload_speed_mps: Vec<f64>,
    /// Gate passages (race; empty for hover).
    pub gate_passages: Vec<GatePassage>,
    /// Applied collective thrust per quad [N] (`thrust_n[i][k]`: quad i, sample k).
    pub thrust_n: Vec<Vec<f64>>,
    /// Collective thrust limit of one quad [N] (the model's 4 motors at their limit).
    pub thrust_limit_n: f64,
    /// Commanded body-rate limits about body x, y, z [rad/s].
    pub max_body_rate_radps: [f64; 3],
    /// Commanded body rates per quad [rad/s, quad body] (`[i][k] = [x, y, z]`).
    pub commanded_body_rate_radps: Vec<Vec<[f64; 3]>>,
    /// Actual body rates per quad [rad/s, quad body].
    pub body_rate_radps: Vec<Vec<[f64; 3]>>,
    /// Link tension per link [N] (positive pulls, negative pushes).
    pub link_tension_n: Vec<Vec<f64>>,
    /// Hover: distance [m] from the CSV's (rounded) payload position to the goal, rounded as a
    /// length; `None` for race.
    pub goal_distance_m: Option<Vec<f64>>,
}

impl EpisodeSeries {
    /// The series of `trace`, rounded as the CSV rounds them.
    pub fn of(scene: &Scene, trace: &EpisodeTrace) -> Self {
        let n = scene.n();
        let round3 = |v: DVec3, q: Quantity| v.to_array().map(|x| rounded(x, q));
        let per_quad = |f: &dyn Fn(&super::super::record::QuadSample) -> f64| -> Vec<Vec<f64>> {
            (0..n)
                .map(|i| {
                    trace
                        .samples
                        .iter()
                        .map(|s| rounded(f(&s.quads[i]), Quantity::Force))
                        .collect()
                })
                .collect()
        };
        let per_quad3 = |commanded: bool| -> Vec<Vec<[f64; 3]>> {
            (0..n)
                .map(|i| {
                    trace
                        .samples
                        .iter()
                        .map(|s| {
                            let q = &s.quads[i];
                            let rate = if commanded {
                                q.commanded_body_rate
                            } else {
                                q.body_rate
                            };
                            round3(rate, Quantity::BodyRate)
                        })
                        .collect()
                })
                .collect()
        };
        Self {
            episode: trace.episode,
            time_s: trace
                .samples
                .iter()
                .map(|s| rounded(s.time, Quantity::Time))
                .collect(),
            payload_speed_mps: trace
                .samples
                .iter()
                .map(|s| {
                    let v = DVec3::from(round3(s.payload.velocity, Quantity::Velocity));
                    rounded(v.length(), Quantity::Velocity)
                })
                .collect(),
            gate_passages: trace
                .passages
                .iter()
                .map(|p| GatePassage {
                    time_s: rounded(p.time_s, Quantity::Time),
                    ..*p
                })
                .collect(),
            thrust_n: per_quad(&|q| q.thrust),
            thrust_limit_n: rounded(scene.thrust_limit, Quantity::Force),
            max_body_rate_radps: round3(scene.max_body_rate, Quantity::BodyRate),
            commanded_body_rate_radps: per_quad3(true),
            body_rate_radps: per_quad3(false),
            link_tension_n: per_quad(&|q| q.tension),
            goal_distance_m: scene.goal.map(|g| {
                trace
                    .samples
                    .iter()
                    .map(|s| {
                        let p = DVec3::from(round3(s.payload.position, Quantity::Length));
                        rounded((p - g).length(), Quantity::Length)
                    })
                    .collect()
            }),
        }
    }

    /// Payload speed [m/s] at time `t` [s], linearly interpolated between samples (for marking
    /// gate passages on the speed curve).
    pub fn speed_at(&self, t: f64) -> f64 {
        let k = self.time_s.partition_point(|&s| s < t);
        if k == 0 {
            return self.payload_speed_mps.first().copied().unwrap_or(0.0);
        }
        if k >= self.time_s.len() {
            return self.payload_speed_mps.last().copied().unwrap_or(0.0);
        }
        let (t0, t1) = (self.time_s[k - 1], self.time_s[k]);
        let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        self.payload_speed_mps[k - 1]
            + f * (self.payload_speed_mps[k] - self.payload_speed_mps[k - 1])
    }
}
