//! A reference line for the race reward: its config and the index the reward queries.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::finite_nonneg;
use crate::TaskError;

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
    /// every segment: the definition that [`ReferenceIndex`] (what the reward
    /// uses) is tested against.
    pub fn distance(&self, p: DVec3) -> f64 {
        let mut best = f64::INFINITY;
        for line in &self.lines {
            for w in line.windows(2) {
                let a = DVec3::from_array(w[0]);
                let d = DVec3::from_array(w[1]) - a;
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

    /// Checks finite weights ≥ 0 and at least one line, each of at least 2 finite points;
    /// errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), TaskError> {
        finite_nonneg(&format!("{prefix}.weight"), self.weight)?;
        finite_nonneg(&format!("{prefix}.tube_m"), self.tube_m)?;
        if self.lines.is_empty() {
            return Err(TaskError::invalid(
                format!("{prefix}.lines"),
                "must hold at least one line",
            ));
        }
        for (k, line) in self.lines.iter().enumerate() {
            if line.len() < 2 {
                return Err(TaskError::invalid(
                    format!("{prefix}.lines[{k}]"),
                    format!("must have at least 2 points, has {}", line.len()),
                ));
            }
            if let Some(j) = line.iter().position(|q| q.iter().any(|v| !v.is_finite())) {
                return Err(TaskError::invalid(
                    format!("{prefix}.lines[{k}][{j}]"),
                    "must be finite",
                ));
            }
        }
        Ok(())
    }
}

/// One segment of a reference line.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    /// Start point [m, world].
    start: DVec3,
    /// End − start [m].
    direction: DVec3,
    /// 1 / |direction|² [1/m²] (0 for a degenerate segment).
    inv_length_sq: f64,
}

/// A bounding sphere of a run of [`ReferenceIndex::CHUNK`] segments.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bound {
    /// Centre [m, world].
    centre: DVec3,
    /// Radius [m].
    radius: f64,
}

/// A [`ReferenceConfig`]'s lines prepared for fast distance queries: segments
/// with their inverse squared lengths, grouped in runs of [`ReferenceIndex::CHUNK`] with a
/// bounding sphere each, so a query skips every run that cannot hold a nearer point. Gives
/// the same distance as [`ReferenceConfig::distance`] (up to rounding).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceIndex {
    segments: Vec<Segment>,
    /// One per run of [`ReferenceIndex::CHUNK`] segments.
    bounds: Vec<Bound>,
    tube_m: f64,
}

impl ReferenceIndex {
    /// Segments per bounding sphere.
    pub const CHUNK: usize = 16;

    /// Prepares the lines of `rf`.
    pub fn new(rf: &ReferenceConfig) -> Self {
        let mut segments = Vec::new();
        for line in &rf.lines {
            for w in line.windows(2) {
                let a = DVec3::from_array(w[0]);
                let d = DVec3::from_array(w[1]) - a;
                let l2 = d.length_squared();
                segments.push(Segment {
                    start: a,
                    direction: d,
                    inv_length_sq: if l2 > 0.0 { 1.0 / l2 } else { 0.0 },
                });
            }
        }
        let bounds = segments
            .chunks(Self::CHUNK)
            .map(|run| {
                let (lo, hi) = run.iter().fold(
                    (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                    |(lo, hi), sg| {
                        let (a, d) = (sg.start, sg.direction);
                        (lo.min(a).min(a + d), hi.max(a).max(a + d))
                    },
                );
                Bound {
                    centre: 0.5 * (lo + hi),
                    radius: 0.5 * (hi - lo).length(),
                }
            })
            .collect();
        Self {
            segments,
            bounds,
            tube_m: rf.tube_m,
        }
    }

    /// Distance [m] from `p` [m, world] to the nearest point of the lines.
    pub fn distance(&self, p: DVec3) -> f64 {
        let mut best = f64::INFINITY;
        for (k, b) in self.bounds.iter().enumerate() {
            let lower = ((p - b.centre).length() - b.radius).max(0.0);
            if lower * lower >= best {
                continue;
            }
            let end = (k * Self::CHUNK + Self::CHUNK).min(self.segments.len());
            for sg in &self.segments[k * Self::CHUNK..end] {
                let (a, d) = (sg.start, sg.direction);
                let t = ((p - a).dot(d) * sg.inv_length_sq).clamp(0.0, 1.0);
                best = best.min((p - a - t * d).length_squared());
            }
        }
        best.sqrt()
    }

    /// Metres beyond the tube: `max(0, distance − tube_m)`.
    pub fn excess(&self, p: DVec3) -> f64 {
        (self.distance(p) - self.tube_m).max(0.0)
    }
}
