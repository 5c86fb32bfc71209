//! Serde description of a system, validated into a [`crate::Model`].

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Inertia tensor [kg m²] about the body's centre of mass, in its body frame.
///
/// Written either as the three diagonal entries `[Jxx, Jyy, Jzz]` or as a full symmetric 3×3
/// matrix `[[..], [..], [..]]` (row-major).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Inertia {
    /// Principal moments `[Jxx, Jyy, Jzz]` [kg m²].
    Diagonal([f64; 3]),
    /// Full symmetric matrix, rows [kg m²].
    Full([[f64; 3]; 3]),
}

impl Inertia {
    /// The tensor as a row-major 3×3 array [kg m²].
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        match *self {
            Inertia::Diagonal(d) => [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]],
            Inertia::Full(m) => m,
        }
    }
}

impl Serialize for Inertia {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Inertia::Diagonal(d) => d.serialize(s),
            Inertia::Full(m) => m.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Inertia {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Entry {
            Num(f64),
            Row(Vec<f64>),
        }
        use serde::de::Error;
        let entries = Vec::<Entry>::deserialize(d)?;
        let bad =
            || D::Error::custom("expected 3 numbers (diagonal, kg m²) or a 3×3 matrix of numbers");
        if entries.len() != 3 {
            return Err(bad());
        }
        match &entries[0] {
            Entry::Num(_) => {
                let mut out = [0.0; 3];
                for (o, e) in out.iter_mut().zip(&entries) {
                    match e {
                        Entry::Num(v) => *o = *v,
                        Entry::Row(_) => return Err(bad()),
                    }
                }
                Ok(Inertia::Diagonal(out))
            }
            Entry::Row(_) => {
                let mut out = [[0.0; 3]; 3];
                for (o, e) in out.iter_mut().zip(&entries) {
                    match e {
                        Entry::Row(r) if r.len() == 3 => o.copy_from_slice(r),
                        _ => return Err(bad()),
                    }
                }
                Ok(Inertia::Full(out))
            }
        }
    }
}

/// The payload: a rigid body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// Mass m0 [kg], > 0.
    pub mass: f64,
    /// Inertia J0 about its centre of mass, payload frame [kg m²]; positive definite.
    pub inertia: Inertia,
}

/// One quadrotor and the link that ties it to the payload.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadSpec {
    /// Mass m_i [kg], > 0.
    pub mass: f64,
    /// Inertia J_i about its centre of mass, quad body frame [kg m²]; positive definite.
    pub inertia: Inertia,
    /// Link length l_i [m], > 0 (payload attachment point to quad centre of mass).
    pub link_length: f64,
    /// Attachment point rho_i on the payload, payload frame [m].
    #[serde(default)]
    pub attachment: [f64; 3],
}

/// Rotor and low-level controller parameters shared by all quadrotors (the `rates` input path).
///
/// Motors sit in an X configuration at `arm_length` from the centre, on the body x/y diagonals;
/// motor `k` produces thrust `f_k ∈ [0, max_motor_thrust]` along body z and a yaw reaction
/// moment `± torque_coefficient · f_k`. The body-rate controller commands the moment
/// `M = J (K ⊙ (Ω_cmd − Ω)) + Ω × J Ω` with `K = rate_gain`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSpec {
    /// Distance from the body centre to each rotor axis [m]. Default 0.17.
    pub arm_length: f64,
    /// Rotor drag torque per unit thrust [N m / N = m]. Default 0.016.
    pub torque_coefficient: f64,
    /// Largest thrust of one motor [N]. Default 8.299 (the seed's value).
    pub max_motor_thrust: f64,
    /// Proportional body-rate gains `K` about body x, y, z [1/s]. Default [20, 20, 10].
    pub rate_gain: [f64; 3],
    /// Limit of the commanded body rates about body x, y, z [rad/s]. Default [8, 8, 4].
    pub max_body_rate: [f64; 3],
}

impl Default for ActuatorSpec {
    fn default() -> Self {
        Self {
            arm_length: 0.17,
            torque_coefficient: 0.016,
            max_motor_thrust: 8.299,
            rate_gain: [20.0, 20.0, 10.0],
            max_body_rate: [8.0, 8.0, 4.0],
        }
    }
}

/// A whole system: gravity, payload, quadrotors with their links, actuators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    /// Gravitational acceleration g [m/s²] (gravity is `-g e3`, e3 up). Default 9.81.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// The payload.
    pub payload: PayloadSpec,
    /// The quadrotors, at least one.
    pub quads: Vec<QuadSpec>,
    /// Rotor and body-rate controller parameters (used by the `rates` input only).
    #[serde(default)]
    pub actuator: ActuatorSpec,
}

fn default_gravity() -> f64 {
    9.81
}
