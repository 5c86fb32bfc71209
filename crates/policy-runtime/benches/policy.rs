//! Time per `Policy::run` call for the 48 -> 64 -> 64 -> 12 fixture MLP at batch 1 and 100, and
//! per `ExactMlp::forward` call for an ES population of race1's size (33 members x 16 rows of a
//! 42 -> 128 -> 128 -> 4 MLP), with the hidden units' ELU on both branches and with every hidden
//! unit positive (no `expm1`).
//!
//! `cargo bench -p slung-policy-runtime` (criterion prints the time per call).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use slung_policy_runtime::{ExactMlp, MemberLayer, Policy};

/// A fixture of the checkout under test (`CARGO_MANIFEST_DIR` as cargo sets it at run time,
/// else as at compile time).
fn fixture(name: &str) -> String {
    let crate_dir = std::env::var("CARGO_MANIFEST_DIR")
        .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned());
    format!("{crate_dir}/fixtures/{name}")
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("mlp48x64x64x12");
    for (label, file) in [
        ("symbolic", "mlp48x12.onnx"),
        ("batch1", "mlp48x12_batch1.onnx"),
    ] {
        let policy = Policy::load(fixture(file)).expect("fixture loads");
        for batch in [1_usize, 100] {
            let obs: Vec<f32> = (0..batch * policy.obs_dim())
                .map(|i| ((i % 17) as f32 - 8.0) * 0.1)
                .collect();
            let mut actions = vec![0.0_f32; batch * policy.act_dim()];
            group.throughput(Throughput::Elements(batch as u64));
            group.bench_with_input(BenchmarkId::new(label, batch), &batch, |b, _| {
                b.iter(|| {
                    policy
                        .run(black_box(&obs), black_box(&mut actions))
                        .unwrap()
                })
            });
        }
    }
    group.finish();
}

/// race1's population: `members` weight sets of 42 -> 128 -> 128 -> 4, hidden biases `shift`.
fn population(members: usize, shift: f32) -> ExactMlp {
    let sizes = [42_usize, 128, 128, 4];
    let layers = sizes
        .windows(2)
        .enumerate()
        .map(|(k, w)| MemberLayer {
            inputs: w[0],
            outputs: w[1],
            weights: (0..members * w[0] * w[1])
                .map(|i| ((i * 7919 % 201) as f32 - 100.0) * 0.002)
                .collect(),
            biases: (0..members * w[1])
                .map(|i| ((i % 13) as f32 - 6.0) * 0.05 + if k < 2 { shift } else { 0.0 })
                .collect(),
        })
        .collect();
    ExactMlp::new(vec![0.0; 42], vec![1.0; 42], members, layers).expect("valid weights")
}

fn bench_exact(c: &mut Criterion) {
    let mut group = c.benchmark_group("exact_population_33x16");
    let (members, rows) = (33, 16);
    let obs: Vec<f32> = (0..members * rows * 42)
        .map(|i| ((i % 23) as f32 - 11.0) * 0.1)
        .collect();
    for (label, shift) in [("elu", 0.0_f32), ("all_positive", 100.0)] {
        let mlp = population(members, shift);
        let mut out = vec![0.0_f32; members * rows * 4];
        group.throughput(Throughput::Elements((members * rows) as u64));
        group.bench_function(label, |b| {
            b.iter(|| {
                mlp.forward(black_box(&obs), rows, black_box(&mut out))
                    .unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench, bench_exact);
criterion_main!(benches);
