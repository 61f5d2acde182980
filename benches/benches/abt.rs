//! Criterion benchmarks of ABT: episodes per second (reported as elements/s) for the first plan
//! of an episode with TAPIR's settings (exact-MDP heuristic at new leaves), one and two threads.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use ubnav_benches::abt::{rocksample_config, tag_config};
use ubnav_benches::{rocksample_7_8, tag};
use ubnav_core::Pomdp;
use ubnav_core::solvers::{Abt, AbtConfig, Budget};

const EPISODES: u64 = 50_000;

fn bench_model<M>(c: &mut Criterion, name: &str, model: impl Fn() -> M, config: impl Fn(Budget, u64) -> AbtConfig)
where
    M: Pomdp + Sync,
    M::State: Send + Sync,
    M::Observation: Send + Sync,
{
    let mut group = c.benchmark_group(format!("abt/{name}"));
    group.throughput(Throughput::Elements(EPISODES));
    group.sample_size(20);
    for threads in [1, 2] {
        group.bench_function(format!("threads_{threads}"), |b| {
            let mut seed = 0;
            b.iter_batched(
                || {
                    seed += 1;
                    Abt::new(model(), AbtConfig { threads, ..config(Budget::simulations(EPISODES), seed) }).unwrap()
                },
                // Return the solver too, so that freeing its histories is not timed.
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
    bench_model(c, "rocksample_7_8", rocksample_7_8, rocksample_config);
}

fn tag_benchmark(c: &mut Criterion) {
    bench_model(c, "tag", tag, tag_config);
}

criterion_group!(benches, rocksample, tag_benchmark);
criterion_main!(benches);
