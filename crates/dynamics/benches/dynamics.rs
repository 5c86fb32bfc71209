//! ns per dynamics evaluation and per RK4 step, n = 1, 3, 6, 12, f64.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use slung_dynamics::{derivative, presets, Input, Integrator, Scratch};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("dynamics");
    for n in [1usize, 3, 6, 12] {
        let (model, state, values) = presets::benchmark_case(n);
        let input = Input::rates(&values);
        let mut scratch = Scratch::new(&model);
        let mut out = vec![0.0; state.as_slice().len()];
        group.bench_with_input(BenchmarkId::new("eval", n), &n, |b, _| {
            b.iter(|| {
                derivative(
                    &model,
                    black_box(state.as_slice()),
                    &input,
                    &mut out,
                    &mut scratch,
                )
            })
        });
        let mut s = state.clone();
        group.bench_with_input(BenchmarkId::new("rk4_step", n), &n, |b, _| {
            b.iter(|| {
                Integrator::Rk4.step(
                    &model,
                    black_box(s.as_mut_slice()),
                    &input,
                    1e-4,
                    &mut scratch,
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
