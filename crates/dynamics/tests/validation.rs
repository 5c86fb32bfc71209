//! Bad specs and states are refused with errors naming the field.

use slung_dynamics::{presets, Inertia, Model, State, StateSpec, SystemSpec};

fn err(spec: &SystemSpec) -> String {
    Model::new(spec).unwrap_err().to_string()
}

#[test]
fn bad_parameters_name_their_field() {
    let mut s = presets::hover3();
    s.payload.mass = -1.0;
    assert!(err(&s).contains("payload.mass"));
    let mut s = presets::hover3();
    s.quads[2].link_length = 0.0;
    assert!(err(&s).contains("quads[2].link_length"));
    let mut s = presets::hover3();
    s.quads[1].mass = f64::NAN;
    assert!(err(&s).contains("quads[1].mass"));
    let mut s = presets::hover3();
    s.quads[0].inertia = Inertia::Diagonal([0.1, -0.1, 0.1]);
    assert!(err(&s).contains("quads[0].inertia") && err(&s).contains("positive definite"));
    let mut s = presets::hover3();
    s.payload.inertia = Inertia::Full([[1.0, 0.2, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    assert!(err(&s).contains("symmetric"));
    let mut s = presets::hover3();
    s.quads.clear();
    assert!(err(&s).contains("quads"));
    let mut s = presets::hover3();
    s.actuator.max_motor_thrust = 0.0;
    assert!(err(&s).contains("actuator.max_motor_thrust"));
    assert!(presets::by_name("race9").is_err());
}

#[test]
fn inertia_accepts_diagonal_or_matrix_and_rejects_other_shapes() {
    let d: Inertia = serde_json::from_str("[1, 2, 3]").unwrap();
    assert_eq!(d, Inertia::Diagonal([1.0, 2.0, 3.0]));
    let m: Inertia = serde_json::from_str("[[1,0,0],[0,2,0],[0,0,3]]").unwrap();
    assert_eq!(m.matrix(), d.matrix());
    assert!(serde_json::from_str::<Inertia>("[1, 2]").is_err());
    assert!(serde_json::from_str::<Inertia>("[[1,0],[0,2],[0,0]]").is_err());
}

#[test]
fn bad_states_name_their_field_and_small_errors_are_normalised() {
    let model = Model::new(&presets::hover3()).unwrap();
    let good = StateSpec::from_state(&State::hover(&model, [0.0, 0.0, 5.0]));
    let mut s = good.clone();
    s.quads[1].attitude = [1.0 + 5e-7, 0.0, 0.0, 0.0];
    let st = s.to_state(&model).unwrap();
    assert!((st.view().quad_attitude(1).length() - 1.0).abs() < 1e-15);
    s.quads[1].attitude = [1.1, 0.0, 0.0, 0.0];
    assert!(s
        .to_state(&model)
        .unwrap_err()
        .to_string()
        .contains("quads[1].attitude"));
    let mut s = good.clone();
    s.links.pop();
    assert!(s
        .to_state(&model)
        .unwrap_err()
        .to_string()
        .contains("links"));
    let mut s = good.clone();
    s.links[0].direction = [0.0, 0.0, -2.0];
    assert!(s
        .to_state(&model)
        .unwrap_err()
        .to_string()
        .contains("links[0].direction"));
    let mut s = good.clone();
    s.links[2].angular_velocity = [0.0, 0.0, 1.0];
    assert!(s
        .to_state(&model)
        .unwrap_err()
        .to_string()
        .contains("links[2].angular_velocity"));
    let mut s = good;
    s.payload.velocity[1] = f64::INFINITY;
    assert!(s
        .to_state(&model)
        .unwrap_err()
        .to_string()
        .contains("payload.velocity[1]"));
}

#[test]
fn unknown_fields_are_refused() {
    let json = r#"{"mass": 1.0, "inertia": [1,1,1], "link_length": 1.0, "colour": "red"}"#;
    let e = serde_json::from_str::<slung_dynamics::QuadSpec>(json)
        .unwrap_err()
        .to_string();
    assert!(e.contains("colour"));
}
