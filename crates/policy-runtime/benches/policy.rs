//! Time per `Policy::run` call for the 48 -> 64 -> 64 -> 12 fixture MLP at batch 1 and 100.
//!
//! `cargo bench -p slung-policy-runtime` (criterion prints the time per call).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use slung_policy_runtime::Policy;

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

criterion_group!(benches, bench);
criterion_main!(benches);
