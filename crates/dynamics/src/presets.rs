//! The seed thesis' systems (reference.md §2): masses, inertias and link lengths.
//!
//! ```
//! let spec = slung_dynamics::presets::by_name("race3").unwrap();
//! assert_eq!(spec.quads.len(), 3);
//! assert_eq!(spec.quads[1].link_length, 1.0);
//! ```

use crate::{ActuatorSpec, DynamicsError, Inertia, PayloadSpec, QuadSpec, SystemSpec};

/// Payload mass of the seed [kg].
pub const PAYLOAD_MASS: f64 = 0.5;
/// Quadrotor mass of the seed [kg].
pub const QUAD_MASS: f64 = 0.752;
/// Inertia of payload and quadrotors in the seed, diagonal [kg m²].
pub const INERTIA: [f64; 3] = [0.0025, 0.0021, 0.0043];

/// A seed system with the given link lengths [m] (attachments at the payload's centre).
pub fn seed_system(link_lengths: &[f64]) -> SystemSpec {
    SystemSpec {
        gravity: 9.81,
        payload: PayloadSpec {
            mass: PAYLOAD_MASS,
            inertia: Inertia::Diagonal(INERTIA),
        },
        quads: link_lengths
            .iter()
            .map(|&l| QuadSpec {
                mass: QUAD_MASS,
                inertia: Inertia::Diagonal(INERTIA),
                link_length: l,
                attachment: [0.0; 3],
            })
            .collect(),
        actuator: ActuatorSpec::default(),
    }
}

/// One quadrotor, 0.3 m link (seed §3.1).
pub fn hover1() -> SystemSpec {
    seed_system(&[0.3])
}
/// Three quadrotors, links 1, 1, 0.5 m (seed §3.1).
pub fn hover3() -> SystemSpec {
    seed_system(&[1.0, 1.0, 0.5])
}
/// One quadrotor, 0.3 m link (seed §3.2).
pub fn race1() -> SystemSpec {
    seed_system(&[0.3])
}
/// Three quadrotors, links 0.3, 1, 0.5 m (seed §3.2).
pub fn race3() -> SystemSpec {
    seed_system(&[0.3, 1.0, 0.5])
}

/// Names accepted by [`by_name`].
pub const NAMES: [&str; 4] = ["hover1", "hover3", "race1", "race3"];

/// Looks a preset up by name (`hover1`, `hover3`, `race1`, `race3`).
pub fn by_name(name: &str) -> Result<SystemSpec, DynamicsError> {
    match name {
        "hover1" => Ok(hover1()),
        "hover3" => Ok(hover3()),
        "race1" => Ok(race1()),
        "race3" => Ok(race3()),
        other => Err(DynamicsError::UnknownPreset(other.to_string())),
    }
}

/// The benchmark case used by `cargo bench` and `slung bench dynamics`: n seed quadrotors with
/// link lengths 0.5 + 0.1 i m in a 0.4 rad symmetric cone hover at [0, 0, 5] m, and a `rates`
/// input (the hover thrusts and small body-rate commands) — the learning env's hot path.
/// Returns the model, the state and the flat input values.
pub fn benchmark_case(n: usize) -> (crate::Model, crate::State, Vec<f64>) {
    let lengths: Vec<f64> = (0..n).map(|i| 0.5 + 0.1 * i as f64).collect();
    let model = crate::Model::new(&seed_system(&lengths)).expect("seed systems are valid");
    let (state, thrust) = crate::State::symmetric_hover(&model, [0.0, 0.0, 5.0], 0.4);
    let values = crate::Input::pack(&thrust, &vec![[0.1, -0.2, 0.05]; n]);
    (model, state, values)
}
