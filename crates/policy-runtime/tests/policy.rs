//! Integration tests against the fixtures written by `fixtures/make_fixtures.py`.

use std::path::PathBuf;

use approx::assert_abs_diff_eq;
use serde_json::Value;
use slung_policy_runtime::{BatchDim, Policy, PolicyError};

const TOL: f32 = 1e-5;

/// A fixture of the checkout under test. `cargo test` sets `CARGO_MANIFEST_DIR` when it runs
/// the binary too; reading it then (not only at compile time) keeps a test binary reused from a
/// shared target dir, built in another checkout, pointing at this checkout's fixtures.
fn fixture(name: &str) -> PathBuf {
    let crate_dir =
        std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_else(|| env!("CARGO_MANIFEST_DIR").into());
    PathBuf::from(crate_dir).join("fixtures").join(name)
}

fn reference() -> Value {
    let text = std::fs::read_to_string(fixture("mlp48x12_reference.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Rows of a reference matrix, flattened row-major.
fn matrix(v: &Value, cols: usize) -> Vec<f32> {
    let rows = v.as_array().unwrap();
    let mut out = Vec::new();
    for row in rows {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), cols);
        out.extend(row.iter().map(|x| x.as_f64().unwrap() as f32));
    }
    out
}

/// Deterministic pseudo-random observations in [-2, 2).
fn pseudo_obs(rows: usize, cols: usize, mut seed: u64) -> Vec<f32> {
    (0..rows * cols)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 40) as f32 / (1u64 << 24) as f32) * 4.0 - 2.0
        })
        .collect()
}

fn assert_close(got: &[f32], want: &[f32], tol: f32) {
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_abs_diff_eq!(*g, *w, epsilon = tol);
        assert!(g.is_finite(), "non-finite output at {i}");
    }
}

fn check_reference(policy: &Policy, key: &str) {
    let r = &reference()[key];
    let (od, ad) = (
        r["obs_dim"].as_u64().unwrap() as usize,
        r["act_dim"].as_u64().unwrap() as usize,
    );
    policy.expect_sizes(od, ad).unwrap();
    let obs = matrix(&r["obs"], od);
    let want = matrix(&r["actions"], ad);
    let rows = obs.len() / od;
    assert!(rows > 1);
    // All rows in one call.
    let mut got = vec![f32::NAN; rows * ad];
    policy.run(&obs, &mut got).unwrap();
    assert_close(&got, &want, TOL);
    // Row by row.
    for (o, w) in obs.chunks(od).zip(want.chunks(ad)) {
        let mut a = vec![f32::NAN; ad];
        policy.run_one(o, &mut a).unwrap();
        assert_close(&a, w, TOL);
    }
}

#[test]
fn symbolic_batch_matches_numpy_reference() {
    let policy = Policy::load(fixture("mlp48x12.onnx")).unwrap();
    assert_eq!(policy.obs_dim(), 48);
    assert_eq!(policy.act_dim(), 12);
    assert_eq!(policy.batch(), &BatchDim::Symbolic("batch".into()));
    assert_eq!(policy.input_name(), "obs");
    assert_eq!(policy.output_name(), "actions");
    check_reference(&policy, "mlp48x12");
}

#[test]
fn fixed_batch_one_matches_numpy_reference() {
    let policy = Policy::load(fixture("mlp48x12_batch1.onnx")).unwrap();
    assert_eq!(policy.batch(), &BatchDim::One);
    check_reference(&policy, "mlp48x12");
}

#[test]
fn from_bytes_matches_load() {
    let bytes = std::fs::read(fixture("mlp48x12.onnx")).unwrap();
    let policy = Policy::from_bytes(&bytes).unwrap();
    check_reference(&policy, "mlp48x12");
}

#[test]
fn external_data_is_supported_by_load() {
    let policy = Policy::load(fixture("tiny_external.onnx")).unwrap();
    assert_eq!((policy.obs_dim(), policy.act_dim()), (4, 2));
    assert_eq!(policy.metadata()["slung.fixture"], "tiny_external");
    check_reference(&policy, "tiny_external");
}

#[test]
fn external_data_is_refused_by_from_bytes() {
    let bytes = std::fs::read(fixture("tiny_external.onnx")).unwrap();
    let err = Policy::from_bytes(&bytes).unwrap_err();
    assert!(matches!(err, PolicyError::ExternalData { .. }), "{err:?}");
    assert!(err.to_string().contains("Policy::load"), "{err}");
}

#[test]
fn missing_external_data_file_is_an_external_data_error() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("policy-runtime-no-data");
    std::fs::create_dir_all(&dir).unwrap();
    let _ = std::fs::remove_file(dir.join("tiny_external.onnx.data"));
    std::fs::copy(
        fixture("tiny_external.onnx"),
        dir.join("tiny_external.onnx"),
    )
    .unwrap();
    let err = Policy::load(dir.join("tiny_external.onnx")).unwrap_err();
    assert!(matches!(err, PolicyError::ExternalData { .. }), "{err:?}");
}

#[test]
fn batch_of_37_rows_equals_37_single_rows() {
    let symbolic = Policy::load(fixture("mlp48x12.onnx")).unwrap();
    let fixed = Policy::load(fixture("mlp48x12_batch1.onnx")).unwrap();
    let obs = pseudo_obs(37, 48, 7);
    let mut batched = vec![f32::NAN; 37 * 12];
    symbolic.run(&obs, &mut batched).unwrap();
    let mut fixed_rows = vec![f32::NAN; 37 * 12];
    fixed.run(&obs, &mut fixed_rows).unwrap();
    let mut max_diff = 0.0_f32;
    for (i, (o, b)) in obs.chunks(48).zip(batched.chunks(12)).enumerate() {
        let mut single = vec![f32::NAN; 12];
        symbolic.run_one(o, &mut single).unwrap();
        for (s, b) in single.iter().zip(b) {
            max_diff = max_diff.max((s - b).abs());
        }
        assert_close(&single, b, 1e-6);
        assert_close(&fixed_rows[i * 12..(i + 1) * 12], b, 1e-6);
    }
    // Rows should not depend on what else is in the batch (up to summation order).
    eprintln!("max |batch-37 row - batch-1 row| = {max_diff:e}");
    // A batch of 1 through `run` is the same as `run_one`.
    let mut one = vec![f32::NAN; 12];
    symbolic.run(&obs[..48], &mut one).unwrap();
    assert_close(&one, &batched[..12], 1e-6);
}

#[test]
fn empty_batch_is_a_no_op() {
    let policy = Policy::load(fixture("mlp48x12.onnx")).unwrap();
    policy.run(&[], &mut []).unwrap();
}

#[test]
fn metadata_is_read() {
    let policy = Policy::load(fixture("mlp48x12.onnx")).unwrap();
    let md = policy.metadata();
    assert_eq!(md["slung.obs_dim"], "48");
    assert_eq!(md["slung.act_dim"], "12");
    let task: Value = serde_json::from_str(&md["slung.task"]).unwrap();
    assert_eq!(task["task"], "fixture");
    assert_eq!(task["n_quads"], 3);
    // Exactly the metadata the generator wrote.
    let want = reference()["mlp48x12"]["metadata"].clone();
    let got = serde_json::to_value(md).unwrap();
    assert_eq!(got, want);
    // The batch-1 export carries the same metadata.
    let fixed = Policy::load(fixture("mlp48x12_batch1.onnx")).unwrap();
    assert_eq!(fixed.metadata(), md);
}

#[test]
fn missing_file_names_the_path() {
    let path = fixture("no_such_policy.onnx");
    let err = Policy::load(&path).unwrap_err();
    match &err {
        PolicyError::MissingFile { path: p } => assert_eq!(p, &path),
        other => panic!("expected MissingFile, got {other:?}"),
    }
    assert!(err.to_string().contains("no_such_policy.onnx"), "{err}");
}

#[test]
fn directory_is_an_io_error() {
    let err = Policy::load(fixture("")).unwrap_err();
    assert!(matches!(err, PolicyError::Io { .. }), "{err:?}");
}

#[test]
fn truncated_file_is_corrupt() {
    let bytes = std::fs::read(fixture("mlp48x12.onnx")).unwrap();
    for len in [bytes.len() / 2, bytes.len() - 1, 10] {
        let err = Policy::from_bytes(&bytes[..len]).unwrap_err();
        assert!(
            matches!(err, PolicyError::Corrupt { .. }),
            "truncated to {len}: {err:?}"
        );
    }
    // The same through a file on disk.
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("policy-runtime-truncated.onnx");
    std::fs::write(&path, &bytes[..bytes.len() / 3]).unwrap();
    let err = Policy::load(&path).unwrap_err();
    assert!(matches!(err, PolicyError::Corrupt { .. }), "{err:?}");
}

#[test]
fn random_and_empty_bytes_are_corrupt() {
    for seed in 0..20 {
        let bytes: Vec<u8> = pseudo_obs(1, 4096, seed)
            .iter()
            .map(|x| (x * 1000.0) as i32 as u8)
            .collect();
        let err = Policy::from_bytes(&bytes).unwrap_err();
        assert!(
            matches!(err, PolicyError::Corrupt { .. }),
            "seed {seed}: {err:?}"
        );
    }
    let err = Policy::from_bytes(&[]).unwrap_err();
    assert!(matches!(err, PolicyError::Corrupt { .. }), "{err:?}");
    let err = Policy::from_bytes(b"this is not an onnx file\n").unwrap_err();
    assert!(matches!(err, PolicyError::Corrupt { .. }), "{err:?}");
}

#[test]
fn wrong_sizes_are_reported() {
    let policy = Policy::load(fixture("mlp48x12.onnx")).unwrap();
    let err = policy.expect_sizes(47, 12).unwrap_err();
    match err {
        PolicyError::SizeMismatch {
            expected_obs,
            expected_act,
            found_obs,
            found_act,
        } => {
            assert_eq!(
                (expected_obs, expected_act, found_obs, found_act),
                (47, 12, 48, 12)
            );
        }
        other => panic!("expected SizeMismatch, got {other:?}"),
    }
    let msg = policy.expect_sizes(48, 4).unwrap_err().to_string();
    assert!(
        msg.contains("act_dim 4") && msg.contains("act_dim 12"),
        "{msg}"
    );
}

#[test]
fn bad_slice_lengths_are_errors() {
    for file in ["mlp48x12.onnx", "mlp48x12_batch1.onnx"] {
        let policy = Policy::load(fixture(file)).unwrap();
        let bad = |r: Result<(), PolicyError>, what: &str| match r {
            Err(PolicyError::BadSliceLength { what: w, .. }) => assert_eq!(w, what),
            other => panic!("expected BadSliceLength({what}), got {other:?}"),
        };
        bad(policy.run(&[0.0; 47], &mut [0.0; 12]), "obs");
        bad(policy.run(&[0.0; 96], &mut [0.0; 12]), "actions");
        bad(policy.run(&[0.0; 48], &mut [0.0; 13]), "actions");
        bad(policy.run(&[], &mut [0.0; 12]), "actions");
        bad(policy.run_one(&[0.0; 96], &mut [0.0; 24]), "obs");
        bad(policy.run_one(&[0.0; 48], &mut [0.0; 11]), "actions");
    }
}

#[test]
fn bad_signatures_are_refused() {
    let err = Policy::load(fixture("bad_two_outputs.onnx")).unwrap_err();
    assert!(
        matches!(
            err,
            PolicyError::WrongIoCount {
                inputs: 1,
                outputs: 2
            }
        ),
        "{err:?}"
    );
    for (file, needle) in [
        ("bad_rank3.onnx", "rank is 3"),
        ("bad_batch3.onnx", "fixed at 3"),
        ("bad_f64.onnx", "F64"),
    ] {
        let err = Policy::load(fixture(file)).unwrap_err();
        match &err {
            PolicyError::BadTensor { which, reason, .. } => {
                assert_eq!(*which, "input", "{file}");
                assert!(reason.contains(needle), "{file}: {err}");
            }
            other => panic!("{file}: expected BadTensor, got {other:?}"),
        }
    }
}

#[test]
fn clones_run_concurrently() {
    let policy = Policy::load(fixture("mlp48x12.onnx")).unwrap();
    let obs = pseudo_obs(5, 48, 11);
    let mut want = vec![0.0; 5 * 12];
    policy.run(&obs, &mut want).unwrap();
    std::thread::scope(|s| {
        for _ in 0..4 {
            let p = policy.clone();
            let (obs, want) = (&obs, &want);
            let shared = &policy;
            s.spawn(move || {
                for _ in 0..50 {
                    let mut a = vec![0.0; 5 * 12];
                    p.run(obs, &mut a).unwrap();
                    assert_eq!(&a, want);
                    shared.run(obs, &mut a).unwrap();
                    assert_eq!(&a, want);
                }
            });
        }
    });
}
