//! Criterion benchmarks of POMCP: simulations per second (reported as elements/s) for the first
//! plan of an episode, one and two threads.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use ubnav_benches::{pomcp_config, rocksample_7_8};
use ubnav_core::solvers::{Budget, Pomcp};

const SIMULATIONS: u64 = 20_000;

fn rocksample(c: &mut Criterion) {
    let mut group = c.benchmark_group("pomcp/rocksample_7_8");
    group.throughput(Throughput::Elements(SIMULATIONS));
    group.sample_size(20);
    for threads in [1, 2] {
        group.bench_function(format!("threads_{threads}"), |b| {
            let mut seed = 0;
            b.iter_batched(
                || {
                    seed += 1;
                    Pomcp::new(rocksample_7_8(), pomcp_config(Budget::simulations(SIMULATIONS), threads, seed)).unwrap()
                },
                |mut solver| solver.plan().unwrap(),
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, rocksample);
criterion_main!(benches);
