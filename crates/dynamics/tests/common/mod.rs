//! Shared helpers for the dynamics tests: a tiny deterministic RNG and random states.
#![allow(dead_code)]

use glam::{DQuat, DVec3};
use slung_dynamics::{presets, Inertia, Model, State, StateSpec, SystemSpec};

/// SplitMix64: deterministic, dependency-free.
pub struct Rng(pub u64);
impl Rng {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// Vector with entries uniform in [-a, a).
    pub fn vec3(&mut self, a: f64) -> DVec3 {
        DVec3::new(
            self.uniform(-a, a),
            self.uniform(-a, a),
            self.uniform(-a, a),
        )
    }
    /// Uniform unit vector.
    pub fn unit(&mut self) -> DVec3 {
        loop {
            let v = self.vec3(1.0);
            if v.length() > 0.1 && v.length() < 1.0 {
                return v.normalize();
            }
        }
    }
    /// Random rotation.
    pub fn quat(&mut self) -> DQuat {
        let v = self.unit();
        DQuat::from_axis_angle(v, self.uniform(0.0, std::f64::consts::TAU))
    }
}

/// A system with random masses, full inertias, link lengths and (optionally) attachments.
pub fn random_system(rng: &mut Rng, n: usize, attachments: bool) -> SystemSpec {
    let mut spec = presets::seed_system(&vec![1.0; n]);
    spec.payload.mass = rng.uniform(0.2, 1.5);
    spec.payload.inertia = random_inertia(rng);
    for q in &mut spec.quads {
        q.mass = rng.uniform(0.3, 1.2);
        q.inertia = random_inertia(rng);
        q.link_length = rng.uniform(0.2, 1.5);
        if attachments {
            q.attachment = rng.vec3(0.3).to_array();
        }
    }
    spec
}

/// Random symmetric positive definite inertia: R diag(d) Rᵀ.
pub fn random_inertia(rng: &mut Rng) -> Inertia {
    let d = DVec3::new(
        rng.uniform(0.002, 0.01),
        rng.uniform(0.002, 0.01),
        rng.uniform(0.002, 0.01),
    );
    let r = glam::DMat3::from_quat(rng.quat());
    let m = r * glam::DMat3::from_diagonal(d) * r.transpose();
    let c = m.to_cols_array_2d();
    // symmetric: rows == cols
    Inertia::Full([
        [c[0][0], c[1][0], c[2][0]],
        [c[0][1], c[1][1], c[2][1]],
        [c[0][2], c[1][2], c[2][2]],
    ])
}

/// A random state on the manifolds, with velocities of size up to `speed`.
pub fn random_state(rng: &mut Rng, model: &Model, speed: f64) -> State {
    let n = model.n();
    let arr4 = |q: DQuat| [q.w, q.x, q.y, q.z];
    let mut spec = StateSpec::from_state(&State::hover(model, [0.0, 0.0, 3.0]));
    spec.payload.position = rng.vec3(2.0).to_array();
    spec.payload.velocity = rng.vec3(speed).to_array();
    spec.payload.attitude = arr4(rng.quat());
    spec.payload.angular_velocity = rng.vec3(speed).to_array();
    for i in 0..n {
        let q = rng.unit();
        let w = rng.vec3(speed);
        spec.links[i].direction = q.to_array();
        spec.links[i].angular_velocity = (w - q.dot(w) * q).to_array();
        spec.quads[i].attitude = arr4(rng.quat());
        spec.quads[i].angular_velocity = rng.vec3(speed).to_array();
    }
    spec.to_state(model).unwrap()
}
