//! Race tracks: ordered gates, start pose, arena — TOML data a user can write.
//!
//! A gate's frame has its x axis along the passing direction (the gate normal), y to the left
//! and z up for a yaw-only gate. The opening is `opening = [width, height]` [m] centred on the
//! gate position; the frame is a border of width `frame` [m] around it. Passing: the payload's
//! centre crosses the gate plane in the passing direction inside the opening, detected on the
//! segment between consecutive states (no tunnelling at any speed). Crossing the plane inside the
//! frame border (either way) is a crash.

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::arena::ArenaConfig;
use crate::error::finite;
use crate::TaskError;

/// Start pose of a track.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    /// Payload start position [m, world].
    pub position: [f64; 3],
    /// Heading of the system at the start [deg] (rotates the hover configuration).
    #[serde(default)]
    pub yaw_deg: f64,
}

/// Gate defaults applied where a gate leaves a value out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GateDefaults {
    /// Opening `[width, height]` [m]. Default 1.5 × 1.5.
    pub opening: [f64; 2],
    /// Frame border width [m]. Default 0.25.
    pub frame: f64,
}

impl Default for GateDefaults {
    fn default() -> Self {
        Self {
            opening: [1.5, 1.5],
            frame: 0.25,
        }
    }
}

/// One gate as written.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateSpec {
    /// Centre of the opening [m, world].
    pub position: [f64; 3],
    /// Passing direction as a yaw [deg]: `(cos yaw, sin yaw, 0)`; the gate is vertical.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_deg: Option<f64>,
    /// Full orientation (gate frame to world) as a unit quaternion `[w, x, y, z]`; its x axis is
    /// the passing direction. Exclusive with `yaw_deg`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<[f64; 4]>,
    /// Opening `[width, height]` [m]; default from `[defaults]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opening: Option<[f64; 2]>,
    /// Frame border width [m]; default from `[defaults]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<f64>,
}

/// A track as written in TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackSpec {
    /// Track name.
    pub name: String,
    /// Start pose.
    pub start: StartPose,
    /// Arena bounds (ground at `min.z`).
    pub arena: ArenaConfig,
    /// Gate defaults.
    #[serde(default)]
    pub defaults: GateDefaults,
    /// Gates in passing order (at least one).
    pub gates: Vec<GateSpec>,
}

/// A validated gate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate {
    /// Centre [m, world].
    pub centre: DVec3,
    /// Gate frame to world; column 0 is the passing direction.
    pub rotation: DMat3,
    /// Half width and half height of the opening [m].
    pub half: [f64; 2],
    /// Frame border width [m].
    pub frame: f64,
}

/// What a segment did relative to a gate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Crossing {
    /// The segment does not cross the gate's plane within its outer frame.
    None,
    /// Crossed inside the opening in the passing direction, at the given fraction of the segment.
    Passed(f64),
    /// Crossed inside the opening against the passing direction.
    Reverse,
    /// Crossed the frame border: a crash, at the given point [m, world].
    Frame(DVec3),
}

impl Gate {
    /// Passing direction (unit, world).
    pub fn normal(&self) -> DVec3 {
        self.rotation.col(0)
    }

    /// The four corners of the opening [m, world]: (+y, +z), (−y, +z), (−y, −z), (+y, −z) in the
    /// gate frame.
    pub fn corners(&self) -> [DVec3; 4] {
        let y = self.rotation.col(1) * self.half[0];
        let z = self.rotation.col(2) * self.half[1];
        [
            self.centre + y + z,
            self.centre - y + z,
            self.centre - y - z,
            self.centre + y - z,
        ]
    }

    /// `p` [m, world] in the gate frame [m]: x along the passing direction (0 on the gate
    /// plane), y across, z up the opening.
    #[inline]
    pub fn local(&self, p: DVec3) -> DVec3 {
        self.rotation.transpose() * (p - self.centre)
    }

    /// Margin [m] of a point with gate-frame coordinates `local` (see [`Gate::local`]) to the
    /// opening's border, measured in the gate plane: `min(half_w − |y|, half_h − |z|)`,
    /// positive inside the opening (the distance to the nearest frame edge), negative outside.
    /// For a passage point this is the payload's clearance to the frame.
    ///
    /// ```
    /// use glam::DVec3;
    /// let g = &slung_tasks::resolve_track("split_s").unwrap().gates[0]; // 1.5 m × 1.5 m
    /// assert!((g.edge_margin(g.local(g.centre)) - 0.75).abs() < 1e-12);
    /// assert!((g.edge_margin(g.local(g.centre + 0.5 * DVec3::Y + 0.1 * DVec3::Z)) - 0.25).abs() < 1e-12);
    /// assert!(g.edge_margin(g.local(g.centre + 1.0 * DVec3::Z)) < 0.0);
    /// ```
    #[inline]
    pub fn edge_margin(&self, local: DVec3) -> f64 {
        (self.half[0] - local.y.abs()).min(self.half[1] - local.z.abs())
    }

    /// Distance [m] from `p` [m, world] to the nearest point of the opening (the rectangle in
    /// the gate plane), shrunk by `margin` [m] on every side as in
    /// [`Gate::crossing_with_margin`]. Zero on the opening itself.
    ///
    /// ```
    /// use glam::DVec3;
    /// let g = &slung_tasks::resolve_track("split_s").unwrap().gates[0]; // passing +x
    /// let ahead = g.centre - 2.0 * DVec3::X + 0.5 * DVec3::Y;
    /// assert!((g.distance_to_opening(ahead, 0.0) - 2.0).abs() < 1e-12);
    /// let beside = g.centre + 1.75 * DVec3::Y;
    /// assert!((g.distance_to_opening(beside, 0.0) - 1.0).abs() < 1e-12);
    /// assert!((g.distance_to_opening(beside, 0.25) - 1.25).abs() < 1e-12);
    /// ```
    pub fn distance_to_opening(&self, p: DVec3, margin: f64) -> f64 {
        let local = self.rotation.transpose() * (p - self.centre);
        let m = margin.clamp(0.0, 0.9 * self.half[0].min(self.half[1]));
        let (hy, hz) = (self.half[0] - m, self.half[1] - m);
        let dy = (local.y.abs() - hy).max(0.0);
        let dz = (local.z.abs() - hz).max(0.0);
        (local.x * local.x + dy * dy + dz * dz).sqrt()
    }

    /// Classifies the straight segment `a → b` [m, world].
    pub fn crossing(&self, a: DVec3, b: DVec3) -> Crossing {
        self.crossing_with_margin(a, b, 0.0)
    }

    /// As [`Gate::crossing`], with the opening shrunk by `margin` [m] on every side (the band
    /// between counts as frame): a training-time safety margin. `margin` is capped so that
    /// some opening remains.
    pub fn crossing_with_margin(&self, a: DVec3, b: DVec3, margin: f64) -> Crossing {
        let n = self.normal();
        let da = n.dot(a - self.centre);
        let db = n.dot(b - self.centre);
        let forward = da < 0.0 && db >= 0.0;
        let backward = da >= 0.0 && db < 0.0;
        if !(forward || backward) {
            return Crossing::None;
        }
        let t = da / (da - db);
        let p = a + t * (b - a);
        let local = self.rotation.transpose() * (p - self.centre);
        let (y, z) = (local.y.abs(), local.z.abs());
        let m = margin.clamp(0.0, 0.9 * self.half[0].min(self.half[1]));
        if y <= self.half[0] - m && z <= self.half[1] - m {
            if forward {
                Crossing::Passed(t)
            } else {
                Crossing::Reverse
            }
        } else if y <= self.half[0] + self.frame && z <= self.half[1] + self.frame {
            Crossing::Frame(p)
        } else {
            Crossing::None
        }
    }
}

/// A validated track.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The spec it was built from.
    pub spec: TrackSpec,
    /// Gates in order.
    pub gates: Vec<Gate>,
}

impl Track {
    /// Validates a spec. Errors name the field (`gates[2].opening`, …).
    pub fn new(spec: TrackSpec) -> Result<Self, TaskError> {
        if spec.gates.is_empty() {
            return Err(TaskError::invalid(
                "gates",
                "a track needs at least one gate",
            ));
        }
        spec.arena.validate("arena")?;
        finite("start.position", &spec.start.position)?;
        finite("start.yaw_deg", &[spec.start.yaw_deg])?;
        if !spec.arena.contains(spec.start.position) {
            return Err(TaskError::invalid(
                "start.position",
                "is not inside the arena",
            ));
        }
        let mut gates = Vec::with_capacity(spec.gates.len());
        for (i, g) in spec.gates.iter().enumerate() {
            let f = |n: &str| format!("gates[{i}].{n}");
            finite(&f("position"), &g.position)?;
            if !spec.arena.contains(g.position) {
                return Err(TaskError::invalid(f("position"), "is not inside the arena"));
            }
            let opening = g.opening.unwrap_or(spec.defaults.opening);
            finite(&f("opening"), &opening)?;
            if opening[0] <= 0.0 || opening[1] <= 0.0 {
                return Err(TaskError::invalid(
                    f("opening"),
                    format!("width and height must be > 0, got {opening:?}"),
                ));
            }
            let frame = g.frame.unwrap_or(spec.defaults.frame);
            if !(frame.is_finite() && frame >= 0.0) {
                return Err(TaskError::invalid(
                    f("frame"),
                    format!("must be finite and ≥ 0, got {frame}"),
                ));
            }
            let rotation = match (g.yaw_deg, g.orientation) {
                (Some(_), Some(_)) => {
                    return Err(TaskError::invalid(
                        f("orientation"),
                        "give either yaw_deg or orientation, not both",
                    ))
                }
                (None, None) => {
                    return Err(TaskError::invalid(
                        f("yaw_deg"),
                        "a gate needs yaw_deg or orientation",
                    ))
                }
                (Some(yaw), None) => {
                    finite(&f("yaw_deg"), &[yaw])?;
                    DMat3::from_rotation_z(yaw.to_radians())
                }
                (None, Some(q)) => {
                    finite(&f("orientation"), &q)?;
                    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if (norm - 1.0).abs() > 1e-6 {
                        return Err(TaskError::invalid(
                            f("orientation"),
                            format!("quaternion norm {norm} is not 1"),
                        ));
                    }
                    DMat3::from_quat(DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize())
                }
            };
            gates.push(Gate {
                centre: DVec3::from_array(g.position),
                rotation,
                half: [0.5 * opening[0], 0.5 * opening[1]],
                frame,
            });
        }
        Ok(Self { spec, gates })
    }

    /// Parses and validates TOML text.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, TaskError> {
        let spec: TrackSpec = toml::from_str(text).map_err(|e| TaskError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        Self::new(spec)
    }

    /// A built-in track name or a path to a track TOML file: [`crate::resolve_track`].
    pub fn resolve(name_or_path: &str) -> Result<Self, TaskError> {
        crate::registry::resolve_track(name_or_path)
    }

    /// Number of gates.
    pub fn len(&self) -> usize {
        self.gates.len()
    }

    /// Always false (a valid track has gates).
    pub fn is_empty(&self) -> bool {
        self.gates.is_empty()
    }
}
