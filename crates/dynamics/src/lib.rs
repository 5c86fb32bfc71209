//! Multi-body model of `n` quadrotors carrying one rigid-body payload on rigid, massless links.
//!
//! Conventions (see `docs/model.md`): world frame with `e3` pointing **up** and gravity `-g e3`;
//! rotations map body to world; angular velocities are expressed in the body frame;
//! quaternions are Hamilton, stored `[w, x, y, z]`; `q_i` is the unit vector from quadrotor `i`
//! toward the payload (≈ `-e3` at hover). All quantities are SI (m, s, kg, N, rad).
//!
//! The crate separates
//! - [`SystemSpec`]: the serde description of a system (what users write),
//! - [`Model`]: the validated, immutable parameters compiled from a spec,
//! - [`State`]: the small per-env state, a flat `[f64]` with a fixed [`StateLayout`], read
//!   through [`StateRef`] and written through [`StateMut`],
//! - [`Scratch`]: per-thread work space for derivative evaluation and integration.
//!
//! ```
//! use slung_dynamics::{presets, Input, Integrator, Model, Scratch, State};
//! let model = Model::new(&presets::hover3()).unwrap();
//! let mut state = State::hover(&model, [0.0, 0.0, 5.0]);
//! let thrust = model.static_hover_thrusts();
//! let mut scratch = Scratch::new(&model);
//! let values = Input::pack(&thrust, &[[0.0; 3]; 3]);
//! let input = Input::wrench(&values);
//! for _ in 0..1000 {
//!     Integrator::Rk4.step(&model, state.as_mut_slice(), &input, 1e-3, &mut scratch);
//! }
//! // Static thrusts hold the symmetric hover: the payload has not moved.
//! let p = state.payload_position();
//! assert!((p.z - 5.0).abs() < 1e-9 && p.x.abs() < 1e-9);
//! ```
#![forbid(unsafe_code)]

/// The crate README's examples, run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;

mod control;
mod derivative;
mod error;
mod input;
mod integrate;
mod layout;
mod model;
pub mod presets;
mod spec;
mod state;
mod state_spec;

/// The vector, quaternion and matrix types of this crate's API (`DVec3`, `DQuat`, `DMat3`),
/// re-exported so an embedding program needs no glam dependency of its own.
pub use glam;

pub use control::{ActuatorModel, MotorMixer};
pub use derivative::{derivative, link_tensions, link_tensions_into, Derived, Scratch};
pub use error::DynamicsError;
pub use input::{Input, InputMode};
pub use integrate::{project, Integrator};
pub use layout::StateLayout;
pub use model::{Model, QuadParams};
pub use spec::{ActuatorSpec, Inertia, PayloadSpec, QuadSpec, SystemSpec};
pub use state::{State, StateMut, StateRef};
pub use state_spec::{LinkState, PayloadState, QuadAttitudeState, StateSpec, UNIT_TOLERANCE};
