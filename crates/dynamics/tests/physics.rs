//! Physics of the model: conservation laws, equilibria, symmetries, an independent
//! Newton–Euler cross-check, manifold preservation.

mod common;

use common::{random_state, random_system, Rng};
use glam::{DMat3, DQuat, DVec3};
use slung_dynamics::{
    derivative, link_tensions, presets, Input, Integrator, Model, Scratch, State, StateLayout,
    StateRef,
};

fn energy(model: &Model, s: &[f64]) -> f64 {
    StateRef::new(s, model.layout()).energy(model)
}

fn run(model: &Model, state: &mut State, input: &Input, dt: f64, t_end: f64, integ: Integrator) {
    let mut scratch = Scratch::new(model);
    let steps = (t_end / dt).round() as usize;
    for _ in 0..steps {
        integ.step(model, state.as_mut_slice(), input, dt, &mut scratch);
    }
}

/// With no thrust and no moments (free fall of the linked bodies), mechanical energy is
/// conserved, and RK4's drift shrinks ~16× when dt halves (order 4).
#[test]
fn energy_conserved_without_inputs_and_rk4_converges_at_order_four() {
    let mut rng = Rng(7);
    for (n, attach) in [(1, false), (3, true), (4, false)] {
        let model = Model::new(&random_system(&mut rng, n, attach)).unwrap();
        let s0 = random_state(&mut rng, &model, 2.0);
        let zero = vec![0.0; 4 * n];
        let input = Input::wrench(&zero);
        let e0 = energy(&model, s0.as_slice());
        let mut drifts = Vec::new();
        for dt in [8e-3, 4e-3, 2e-3, 1e-3] {
            let mut s = s0.clone();
            run(&model, &mut s, &input, dt, 2.0, Integrator::Rk4);
            drifts.push((energy(&model, s.as_slice()) - e0).abs());
        }
        assert!(
            drifts[2] < 1e-5 * e0.abs().max(1.0),
            "n={n}: drift {drifts:?}"
        );
        // Compare consecutive halvings while the drift is above the round-off floor.
        let floor = 1e-12 * e0.abs().max(1.0);
        let pairs: Vec<f64> = drifts
            .windows(2)
            .filter(|w| w[1] > floor)
            .map(|w| w[0] / w[1])
            .collect();
        assert!(
            !pairs.is_empty(),
            "n={n}: drifts {drifts:?} all at round-off; use larger steps"
        );
        for ratio in pairs {
            assert!(
                ratio > 10.0 && ratio < 40.0,
                "n={n}: drift ratio {ratio} (drifts {drifts:?}), expected ≈16"
            );
        }
    }
}

/// Forward Euler converges at order one (the seed's integrator).
#[test]
fn euler_converges_at_order_one() {
    let mut rng = Rng(11);
    let model = Model::new(&random_system(&mut rng, 2, false)).unwrap();
    let s0 = random_state(&mut rng, &model, 0.5);
    let zero = vec![0.0; 8];
    let input = Input::wrench(&zero);
    let mut reference = s0.clone();
    run(&model, &mut reference, &input, 1e-4, 0.5, Integrator::Rk4);
    let err = |dt: f64| {
        let mut s = s0.clone();
        run(&model, &mut s, &input, dt, 0.5, Integrator::Euler);
        (s.payload_position() - reference.payload_position()).length()
    };
    let (e1, e2) = (err(1e-3), err(5e-4));
    let ratio = e1 / e2;
    assert!(ratio > 1.7 && ratio < 2.3, "Euler error ratio {ratio}");
}

/// dE/dt equals the input power Σ u_i·v_i + M_i·Omega_i on random states and inputs.
#[test]
fn energy_rate_equals_input_power() {
    let mut rng = Rng(3);
    for trial in 0..40 {
        let n = 1 + trial % 5;
        let model = Model::new(&random_system(&mut rng, n, trial % 2 == 0)).unwrap();
        let s = random_state(&mut rng, &model, 2.0);
        let values: Vec<f64> = (0..4 * n)
            .map(|k| {
                if k % 4 == 0 {
                    rng.uniform(0.0, 30.0)
                } else {
                    rng.uniform(-0.5, 0.5)
                }
            })
            .collect();
        let input = Input::wrench(&values);
        let mut scratch = Scratch::new(&model);
        let mut ds = vec![0.0; s.as_slice().len()];
        derivative(&model, s.as_slice(), &input, &mut ds, &mut scratch);
        // Directional derivative of E along the flow, by central differences.
        let h = 1e-6;
        let plus: Vec<f64> = s
            .as_slice()
            .iter()
            .zip(&ds)
            .map(|(a, b)| a + h * b)
            .collect();
        let minus: Vec<f64> = s
            .as_slice()
            .iter()
            .zip(&ds)
            .map(|(a, b)| a - h * b)
            .collect();
        let de = (energy(&model, &plus) - energy(&model, &minus)) / (2.0 * h);
        let view = s.view();
        let power: f64 = (0..n)
            .map(|i| {
                let u = scratch.thrust[i] * (view.quad_attitude(i) * DVec3::Z);
                u.dot(view.quad_velocity(&model, i))
                    + scratch.moment[i].dot(view.quad_angular_velocity(i))
            })
            .sum();
        assert!(
            (de - power).abs() < 1e-5 * power.abs().max(1.0),
            "trial {trial}: dE/dt {de} vs power {power}"
        );
    }
}

/// Symmetric hover with the static thrusts gives zero accelerations, through both input
/// paths, for n = 1, 3, 4 (cone spread) and the vertical stack.
#[test]
fn symmetric_hover_is_an_equilibrium() {
    for n in [1, 3, 4] {
        let lengths: Vec<f64> = (0..n).map(|i| 0.5 + 0.25 * i as f64).collect();
        let model = Model::new(&presets::seed_system(&lengths)).unwrap();
        let mut cases = vec![(
            State::hover(&model, [1.0, -2.0, 5.0]),
            model.static_hover_thrusts(),
        )];
        cases.push(State::symmetric_hover(&model, [1.0, -2.0, 5.0], 0.5));
        for (state, thrust) in cases {
            let values = Input::pack(&thrust, &vec![[0.0; 3]; n]);
            for input in [Input::wrench(&values), Input::rates(&values)] {
                let mut scratch = Scratch::new(&model);
                let mut ds = vec![0.0; state.as_slice().len()];
                derivative(&model, state.as_slice(), &input, &mut ds, &mut scratch);
                let max = ds.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert!(
                    max < 1e-12,
                    "n={n} {:?}: max |derivative| {max}",
                    input.mode
                );
            }
        }
    }
}

/// Builds and solves the Newton–Euler equations with link tensions as Lagrange multipliers, a
/// dense (6 + 4n)² system solved by faer: an independent derivation of the same dynamics.
fn newton_euler(model: &Model, s: &[f64], thrust: &[f64]) -> (DVec3, DVec3, Vec<DVec3>, Vec<f64>) {
    use faer::prelude::*;
    let n = model.n();
    let v = StateRef::new(s, model.layout());
    let g = model.gravity * DVec3::Z;
    let r0 = DMat3::from_quat(v.payload_attitude());
    let w0 = v.payload_angular_velocity();
    let dim = 6 + 4 * n;
    let mut a = Mat::<f64>::zeros(dim, dim);
    let mut b = Mat::<f64>::zeros(dim, 1);
    let m0 = model.payload_mass;
    let j0 = model.payload_inertia;
    let gyro = w0.cross(j0 * w0);
    for r in 0..3 {
        a[(r, r)] = m0;
        b[(r, 0)] = -m0 * g[r];
        for c in 0..3 {
            a[(3 + r, 3 + c)] = j0.col(c)[r];
        }
        b[(3 + r, 0)] = -gyro[r];
    }
    for (i, qp) in model.quads.iter().enumerate() {
        let q = v.link_direction(i);
        let rho = qp.attachment;
        let ai = 6 + 3 * i;
        let ti = 6 + 3 * n + i;
        let u = thrust[i] * (v.quad_attitude(i) * DVec3::Z);
        let lever = rho.cross(r0.transpose() * q);
        for r in 0..3 {
            a[(r, ti)] = q[r];
            a[(3 + r, ti)] = lever[r];
            a[(ai + r, ai + r)] = qp.mass;
            a[(ai + r, ti)] = -q[r];
            b[(ai + r, 0)] = u[r] - qp.mass * g[r];
        }
        let d = qp.link_length * q;
        let ddot = v.payload_velocity() + r0 * w0.cross(rho) - v.quad_velocity(model, i);
        let c = r0 * w0.cross(w0.cross(rho));
        let arm = rho.cross(r0.transpose() * d);
        for r in 0..3 {
            a[(ti, r)] = d[r];
            a[(ti, 3 + r)] = arm[r];
            a[(ti, ai + r)] = -d[r];
        }
        b[(ti, 0)] = -ddot.dot(ddot) - d.dot(c);
    }
    let x = a.partial_piv_lu().solve(&b);
    let get = |o: usize| DVec3::new(x[(o, 0)], x[(o + 1, 0)], x[(o + 2, 0)]);
    let a0 = get(0);
    let alpha0 = get(3);
    let mut wdot = Vec::new();
    let mut tension = Vec::new();
    for (i, qp) in model.quads.iter().enumerate() {
        let q = v.link_direction(i);
        let rho = qp.attachment;
        let ddd = a0 + r0 * alpha0.cross(rho) + r0 * w0.cross(w0.cross(rho)) - get(6 + 3 * i);
        wdot.push(q.cross(ddd) / qp.link_length);
        tension.push(x[(6 + 3 * n + i, 0)]);
    }
    (a0, alpha0, wdot, tension)
}

/// The structured solve (6×6 block + explicit link rows) matches a dense Newton–Euler solve
/// with tensions as multipliers, for random states, attachments and full inertias.
#[test]
fn structured_solve_matches_dense_newton_euler() {
    let mut rng = Rng(99);
    for trial in 0..30 {
        let n = 1 + trial % 6;
        let model = Model::new(&random_system(&mut rng, n, trial % 3 != 0)).unwrap();
        let s = random_state(&mut rng, &model, 1.5);
        let thrust: Vec<f64> = (0..n).map(|_| rng.uniform(0.0, 25.0)).collect();
        let values = Input::pack(&thrust, &vec![[0.0; 3]; n]);
        let input = Input::wrench(&values);
        let mut scratch = Scratch::new(&model);
        let mut ds = vec![0.0; s.as_slice().len()];
        let d = derivative(&model, s.as_slice(), &input, &mut ds, &mut scratch);
        let (a0, alpha0, wdot, tension) = newton_euler(&model, s.as_slice(), &thrust);
        let tol = 1e-9;
        assert!(
            (d.payload_acceleration - a0).length() < tol * (1.0 + a0.length()),
            "trial {trial}: a0"
        );
        assert!(
            (d.payload_angular_acceleration - alpha0).length() < tol * (1.0 + alpha0.length()),
            "trial {trial}: alpha0"
        );
        let layout = model.layout();
        for i in 0..n {
            let o = layout.link(i) + 3;
            let got = DVec3::new(ds[o], ds[o + 1], ds[o + 2]);
            assert!(
                (got - wdot[i]).length() < tol * (1.0 + wdot[i].length()),
                "trial {trial}: omega_{i} dot"
            );
        }
        let t = link_tensions(&model, s.as_slice(), &input, &mut scratch);
        for i in 0..n {
            assert!(
                (t[i] - tension[i]).abs() < tol * (1.0 + tension[i].abs()),
                "trial {trial}: T_{i} {} vs {}",
                t[i],
                tension[i]
            );
        }
    }
}

/// Over a long run with varying inputs the state stays on its manifolds and the quads stay at
/// their link lengths from the attachment points.
#[test]
fn constraints_hold_over_long_runs() {
    let mut rng = Rng(5);
    let model = Model::new(&random_system(&mut rng, 3, true)).unwrap();
    let mut s = random_state(&mut rng, &model, 1.0);
    let mut scratch = Scratch::new(&model);
    for k in 0..20_000 {
        let values: Vec<f64> = (0..12)
            .map(|j| {
                if j % 4 == 0 {
                    9.0 + 3.0 * ((k as f64) * 1e-3 + j as f64).sin()
                } else {
                    0.5 * ((k as f64) * 2e-3 * j as f64).cos()
                }
            })
            .collect();
        Integrator::Rk4.step(
            &model,
            s.as_mut_slice(),
            &Input::rates(&values),
            1e-3,
            &mut scratch,
        );
    }
    let v = s.view();
    assert!(v.is_finite());
    assert!((v.payload_attitude().length() - 1.0).abs() < 1e-12);
    for i in 0..3 {
        let q = v.link_direction(i);
        assert!((q.length() - 1.0).abs() < 1e-12);
        assert!(q.dot(v.link_angular_velocity(i)).abs() < 1e-10);
        assert!((v.quad_attitude(i).length() - 1.0).abs() < 1e-12);
        let qp = &model.quads[i];
        let attach = v.payload_position() + v.payload_attitude() * qp.attachment;
        assert!(((v.quad_position(&model, i) - attach).length() - qp.link_length).abs() < 1e-12);
    }
}

fn rotate_state_about_z(model: &Model, s: &State, yaw: f64) -> State {
    let rz = DQuat::from_rotation_z(yaw);
    let layout = model.layout();
    let mut out = s.as_slice().to_vec();
    let rot3 = |o: usize, out: &mut Vec<f64>| {
        let v = rz * DVec3::new(out[o], out[o + 1], out[o + 2]);
        out[o..o + 3].copy_from_slice(&v.to_array());
    };
    let rotq = |o: usize, out: &mut Vec<f64>| {
        let q = rz * DQuat::from_xyzw(out[o + 1], out[o + 2], out[o + 3], out[o]);
        out[o..o + 4].copy_from_slice(&[q.w, q.x, q.y, q.z]);
    };
    rot3(0, &mut out);
    rot3(3, &mut out);
    rotq(6, &mut out);
    for i in 0..model.n() {
        rot3(layout.link(i), &mut out);
        rot3(layout.link(i) + 3, &mut out);
        rotq(layout.quad(i), &mut out);
    }
    State::from_flat(model, out).unwrap()
}

/// Rotating the whole scene about the (gravity) z axis rotates the result.
#[test]
fn yaw_equivariance() {
    let mut rng = Rng(21);
    let model = Model::new(&random_system(&mut rng, 3, true)).unwrap();
    let s0 = random_state(&mut rng, &model, 0.3);
    let values = Input::pack(
        &[10.0, 12.0, 9.0],
        &[[0.3, -0.2, 0.1], [0.0, 0.5, -0.3], [1.0, 0.2, 0.0]],
    );
    let input = Input::rates(&values);
    let yaw = 1.234;
    let mut a = s0.clone();
    let mut b = rotate_state_about_z(&model, &s0, yaw);
    // The coupled bodies are sensitive to round-off (nearby trajectories separate quickly), so
    // the trajectories are compared over a short horizon; the derivative is compared exactly.
    let t = 0.2;
    run(&model, &mut a, &input, 1e-3, t, Integrator::Rk4);
    run(&model, &mut b, &input, 1e-3, t, Integrator::Rk4);
    let a_rot = rotate_state_about_z(&model, &a, yaw);
    let err = a_rot
        .as_slice()
        .iter()
        .zip(b.as_slice())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    // Quaternion sign is continuous along both runs, so the flat states compare directly.
    assert!(err < 1e-9, "max deviation {err}");
    // Derivative level, on random states: f(Rz s) = Rz f(s).
    for _ in 0..20 {
        let s = random_state(&mut rng, &model, 2.0);
        let mut scratch = Scratch::new(&model);
        let mut d1 = vec![0.0; s.as_slice().len()];
        let mut d2 = d1.clone();
        derivative(&model, s.as_slice(), &input, &mut d1, &mut scratch);
        let sr = rotate_state_about_z(&model, &s, yaw);
        derivative(&model, sr.as_slice(), &input, &mut d2, &mut scratch);
        let d1r = rotate_state_about_z(&model, &State::from_flat(&model, d1).unwrap(), yaw);
        let err = d1r
            .as_slice()
            .iter()
            .zip(&d2)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        let scale = d2.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        assert!(
            err < 1e-12 * scale,
            "derivative deviation {err} (scale {scale})"
        );
    }
}

/// The state layout length is 13 + 13 n.
#[test]
fn layout_length() {
    assert_eq!(StateLayout::new(3).len(), 52);
    assert_eq!(StateLayout::new(1).quad(0), 19);
}
