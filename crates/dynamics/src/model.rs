//! The validated, immutable model compiled from a [`SystemSpec`].

use glam::{DMat3, DVec3};

use crate::control::ActuatorModel;
use crate::layout::StateLayout;
use crate::spec::{Inertia, SystemSpec};
use crate::DynamicsError;

/// Parameters of one quadrotor and its link, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadParams {
    /// Mass m_i [kg].
    pub mass: f64,
    /// Inertia J_i, quad body frame [kg m²].
    pub inertia: DMat3,
    /// Inverse inertia J_i⁻¹ [1/(kg m²)].
    pub inertia_inv: DMat3,
    /// Link length l_i [m].
    pub link_length: f64,
    /// Attachment point rho_i on the payload, payload frame [m].
    pub attachment: DVec3,
}

/// Immutable, validated parameters of a system of `n` quadrotors and one payload.
///
/// Built once with [`Model::new`]; shared read-only by any number of envs and threads.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Gravitational acceleration g [m/s²]; gravity is `-g e3`.
    pub gravity: f64,
    /// Payload mass m0 [kg].
    pub payload_mass: f64,
    /// Payload inertia J0, payload frame [kg m²].
    pub payload_inertia: DMat3,
    /// Inverse payload inertia [1/(kg m²)].
    pub payload_inertia_inv: DMat3,
    /// Quadrotors and links, in order.
    pub quads: Vec<QuadParams>,
    /// Rotor and body-rate controller model.
    pub actuator: ActuatorModel,
    /// True when every attachment rho_i is zero (the payload's rotation decouples).
    pub attachments_at_centre: bool,
    layout: StateLayout,
}

fn check_finite(field: &str, v: f64) -> Result<(), DynamicsError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(DynamicsError::param(
            field,
            format!("must be finite, got {v}"),
        ))
    }
}

fn check_positive(field: &str, v: f64) -> Result<(), DynamicsError> {
    check_finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(DynamicsError::param(field, format!("must be > 0, got {v}")))
    }
}

/// Validates an inertia tensor: finite, symmetric, positive definite.
fn inertia_matrix(field: &str, inertia: &Inertia) -> Result<DMat3, DynamicsError> {
    let m = inertia.matrix();
    for (r, row) in m.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            check_finite(&format!("{field}[{r}][{c}]"), v)?;
        }
    }
    let scale = m[0][0]
        .abs()
        .max(m[1][1].abs())
        .max(m[2][2].abs())
        .max(1e-300);
    for r in 0..3 {
        for c in 0..r {
            if (m[r][c] - m[c][r]).abs() > 1e-9 * scale {
                return Err(DynamicsError::param(
                    field,
                    format!(
                        "must be symmetric, but [{r}][{c}] = {} ≠ [{c}][{r}] = {}",
                        m[r][c], m[c][r]
                    ),
                ));
            }
        }
    }
    // Sylvester's criterion on the leading principal minors.
    let d1 = m[0][0];
    let d2 = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let mat = DMat3::from_cols_array_2d(&m).transpose();
    let d3 = mat.determinant();
    if !(d1 > 0.0 && d2 > 0.0 && d3 > 0.0) {
        return Err(DynamicsError::param(
            field,
            "must be positive definite (all principal moments > 0)",
        ));
    }
    Ok(mat)
}

impl Model {
    /// Validates a spec into a model. Errors name the offending field, e.g.
    /// `quads[2].link_length: must be > 0, got -1`.
    ///
    /// ```
    /// use slung_dynamics::{presets, Model};
    /// let mut spec = presets::hover3();
    /// spec.quads[1].mass = 0.0;
    /// let err = Model::new(&spec).unwrap_err();
    /// assert!(err.to_string().contains("quads[1].mass"));
    /// ```
    pub fn new(spec: &SystemSpec) -> Result<Self, DynamicsError> {
        check_positive("gravity", spec.gravity)?;
        check_positive("payload.mass", spec.payload.mass)?;
        let payload_inertia = inertia_matrix("payload.inertia", &spec.payload.inertia)?;
        if spec.quads.is_empty() {
            return Err(DynamicsError::param(
                "quads",
                "at least one quadrotor is needed",
            ));
        }
        let mut quads = Vec::with_capacity(spec.quads.len());
        for (i, q) in spec.quads.iter().enumerate() {
            check_positive(&format!("quads[{i}].mass"), q.mass)?;
            check_positive(&format!("quads[{i}].link_length"), q.link_length)?;
            for (k, &a) in q.attachment.iter().enumerate() {
                check_finite(&format!("quads[{i}].attachment[{k}]"), a)?;
            }
            let inertia = inertia_matrix(&format!("quads[{i}].inertia"), &q.inertia)?;
            quads.push(QuadParams {
                mass: q.mass,
                inertia,
                inertia_inv: inertia.inverse(),
                link_length: q.link_length,
                attachment: DVec3::from_array(q.attachment),
            });
        }
        let actuator = ActuatorModel::new(&spec.actuator)?;
        let attachments_at_centre = quads.iter().all(|q| q.attachment == DVec3::ZERO);
        Ok(Self {
            gravity: spec.gravity,
            payload_mass: spec.payload.mass,
            payload_inertia,
            payload_inertia_inv: payload_inertia.inverse(),
            layout: StateLayout::new(quads.len()),
            quads,
            actuator,
            attachments_at_centre,
        })
    }

    /// Number of quadrotors n.
    pub fn n(&self) -> usize {
        self.quads.len()
    }

    /// Layout of this model's flat state vector.
    pub fn layout(&self) -> StateLayout {
        self.layout
    }

    /// Total mass m0 + Σ m_i [kg].
    pub fn total_mass(&self) -> f64 {
        self.payload_mass + self.quads.iter().map(|q| q.mass).sum::<f64>()
    }

    /// Collective thrust per quad [N] that holds the vertical-stack hover of
    /// [`crate::State::hover`]: each quad carries its own weight and an equal share of the
    /// payload's, `f_i = (m_i + m0 / n) g`.
    pub fn static_hover_thrusts(&self) -> Vec<f64> {
        let share = self.payload_mass / self.n() as f64;
        self.quads
            .iter()
            .map(|q| (q.mass + share) * self.gravity)
            .collect()
    }

    /// Largest collective thrust of one quad [N] (4 motors at their limit).
    pub fn max_collective_thrust(&self) -> f64 {
        4.0 * self.actuator.max_motor_thrust
    }

    /// Thrust-to-weight ratio of the whole system: n · 4 · f_max / (m_total g).
    pub fn thrust_to_weight(&self) -> f64 {
        self.n() as f64 * self.max_collective_thrust() / (self.total_mass() * self.gravity)
    }
}
