//! Criterion benchmarks of POMCP: simulations per second (reported as elements/s) for the first
//! plan of an episode, one and two threads.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use ubnav_benches::{pomcp_config, rocksample_7_8, tag};
use ubnav_core::Pomdp;
use ubnav_core::solvers::{Budget, Pomcp};

const SIMULATIONS: u64 = 20_000;

/// One plan of `SIMULATIONS` from a fresh solver per iteration (set-up and tear-down not timed).
fn bench_model<M>(c: &mut Criterion, name: &str, model: impl Fn() -> M)
where
    M: Pomdp + Sync,
    M::State: Send + Sync,
    M::Observation: Send,
{
    let mut group = c.benchmark_group(format!("pomcp/{name}"));
    group.throughput(Throughput::Elements(SIMULATIONS));
    group.sample_size(20);
    for threads in [1, 2] {
        group.bench_function(format!("threads_{threads}"), |b| {
            let mut seed = 0;
            b.iter_batched(
                || {
                    seed += 1;
                    Pomcp::new(model(), pomcp_config(Budget::simulations(SIMULATIONS), threads, seed)).unwrap()
                },
                // Return the solver too, so that freeing its trees is not timed.
                |mut solver| {
                    let plan = solver.plan().unwrap();
                    (solver, plan)
                },
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

fn rocksample(c: &mut Criterion) {
    bench_model(c, "rocksample_7_8", rocksample_7_8);
}

fn tag_benchmark(c: &mut Criterion) {
    bench_model(c, "tag", tag);
}

criterion_group!(benches, rocksample, tag_benchmark);
criterion_main!(benches);
