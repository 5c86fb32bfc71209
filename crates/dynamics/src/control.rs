//! Low-level actuation of the `rates` input path: body-rate controller and X-configuration mixer.

use glam::{DMat3, DVec3};

use crate::spec::ActuatorSpec;
use crate::DynamicsError;

/// Allocation between the four motor thrusts of an X-configuration quadrotor and its
/// collective thrust and body moment.
///
/// Motor positions in the body frame (x forward, y left, z up), `d = arm_length / √2`:
/// motor 0 front-right `(+d, −d)`, 1 rear-left `(−d, +d)`, 2 front-left `(+d, +d)`,
/// 3 rear-right `(−d, −d)`. Motors 0 and 1 add `+κ f_k` to the yaw moment, 2 and 3 `−κ f_k`
/// (κ = torque coefficient [m]). So `f = Σ f_k`, `Mx = d(−f0 + f1 + f2 − f3)`,
/// `My = d(−f0 + f1 − f2 + f3)`, `Mz = κ(f0 + f1 − f2 − f3)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorMixer {
    /// Half-diagonal offset d = arm_length / √2 [m].
    pub d: f64,
    /// Rotor torque coefficient κ [m].
    pub kappa: f64,
}

impl MotorMixer {
    /// Motor thrusts [N] that produce collective thrust `f` [N] and body moment `m` [N m]
    /// exactly (no limits).
    #[inline]
    pub fn motors_from_wrench(&self, f: f64, m: DVec3) -> [f64; 4] {
        let a = 0.25 * f;
        let bx = 0.25 * m.x / self.d;
        let by = 0.25 * m.y / self.d;
        let bz = 0.25 * m.z / self.kappa;
        [
            a - bx - by + bz,
            a + bx + by + bz,
            a + bx - by - bz,
            a - bx + by - bz,
        ]
    }

    /// Collective thrust [N] and body moment [N m] of the given motor thrusts [N].
    #[inline]
    pub fn wrench_from_motors(&self, t: [f64; 4]) -> (f64, DVec3) {
        let f = t[0] + t[1] + t[2] + t[3];
        let m = DVec3::new(
            self.d * (-t[0] + t[1] + t[2] - t[3]),
            self.d * (-t[0] + t[1] - t[2] + t[3]),
            self.kappa * (t[0] + t[1] - t[2] - t[3]),
        );
        (f, m)
    }
}

/// Validated actuator parameters: mixer, motor limit, rate controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorModel {
    /// Motor allocation.
    pub mixer: MotorMixer,
    /// Largest thrust of one motor [N].
    pub max_motor_thrust: f64,
    /// Body-rate controller gains about body x, y, z [1/s].
    pub rate_gain: DVec3,
    /// Limit of commanded body rates about body x, y, z [rad/s].
    pub max_body_rate: DVec3,
}

impl ActuatorModel {
    /// Validates the actuator spec (all values finite and > 0).
    pub fn new(spec: &ActuatorSpec) -> Result<Self, DynamicsError> {
        let pos = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(DynamicsError::param(
                    format!("actuator.{field}"),
                    format!("must be finite and > 0, got {v}"),
                ))
            }
        };
        let arm = pos("arm_length", spec.arm_length)?;
        let kappa = pos("torque_coefficient", spec.torque_coefficient)?;
        let fmax = pos("max_motor_thrust", spec.max_motor_thrust)?;
        let mut gain = [0.0; 3];
        let mut rate = [0.0; 3];
        for k in 0..3 {
            gain[k] = pos(&format!("rate_gain[{k}]"), spec.rate_gain[k])?;
            rate[k] = pos(&format!("max_body_rate[{k}]"), spec.max_body_rate[k])?;
        }
        Ok(Self {
            mixer: MotorMixer {
                d: arm / std::f64::consts::SQRT_2,
                kappa,
            },
            max_motor_thrust: fmax,
            rate_gain: DVec3::from_array(gain),
            max_body_rate: DVec3::from_array(rate),
        })
    }

    /// Motor thrusts [N], each in `[0, max_motor_thrust]`, realising collective thrust `f` [N]
    /// and moment `m` [N m] as closely as the limits allow.
    ///
    /// Desaturation: when a motor would exceed the upper limit, all four are first lowered by
    /// the same amount (keeping the moment, giving up collective thrust, never below zero for the
    /// lowest motor); then each is clipped to the limits.
    #[inline]
    pub fn saturate(&self, f: f64, m: DVec3) -> [f64; 4] {
        let mut t = self.mixer.motors_from_wrench(f, m);
        let hi = t[0].max(t[1]).max(t[2]).max(t[3]);
        let lo = t[0].min(t[1]).min(t[2]).min(t[3]);
        if hi > self.max_motor_thrust {
            let shift = (hi - self.max_motor_thrust).min(lo.max(0.0));
            for v in &mut t {
                *v -= shift;
            }
        }
        for v in &mut t {
            // `max` then `min` also maps NaN to 0 (f64::max ignores NaN).
            *v = v.max(0.0).min(self.max_motor_thrust);
        }
        t
    }

    /// The wrench actually applied on the `rates` path: collective thrust command `f_cmd` [N]
    /// and body-rate command `rate_cmd` [rad/s] (clipped to `±max_body_rate`), for a quad with
    /// inertia `j` [kg m²] spinning at `omega` [rad/s, body]. Returns the clipped motors' thrust
    /// [N] and moment [N m, body].
    ///
    /// The controller asks for `M = J (K ⊙ (Ω_cmd − Ω)) + Ω × J Ω`.
    #[inline]
    pub fn rate_control(
        &self,
        j: &DMat3,
        omega: DVec3,
        f_cmd: f64,
        rate_cmd: DVec3,
    ) -> (f64, DVec3) {
        let cmd = rate_cmd.clamp(-self.max_body_rate, self.max_body_rate);
        let m_des = *j * (self.rate_gain * (cmd - omega)) + omega.cross(*j * omega);
        let motors = self.saturate(f_cmd, m_des);
        self.mixer.wrench_from_motors(motors)
    }
}
