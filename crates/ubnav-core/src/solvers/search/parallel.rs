//! Root parallelisation: one tree per thread, how many threads a search may run.

/// The most search threads (root-parallel trees) a solver runs: far beyond what any machine
/// gains from, low enough that a mistyped count is refused instead of spawning threads by the
/// thousand.
pub const MAX_THREADS: usize = 256;

/// Why `threads` is no thread count for a search, if it is not.
pub fn threads_problem(threads: usize) -> Option<String> {
    (!(1..=MAX_THREADS).contains(&threads)).then(|| format!("threads must be from 1 to {MAX_THREADS}, not {threads}"))
}

/// Runs `f(t, &mut items[t])` for every item, item 0 on the calling thread and the others on
/// scoped threads (root parallelisation); the results in item order. A panic in a thread is
/// resumed on the caller.
pub fn run_parallel<T: Send, R: Send>(items: &mut [T], f: impl Fn(usize, &mut T) -> R + Sync) -> Vec<R> {
    let Some((first, rest)) = items.split_first_mut() else { return Vec::new() };
    if rest.is_empty() {
        return vec![f(0, first)];
    }
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = rest.iter_mut().enumerate().map(|(t, item)| scope.spawn(move || f(t + 1, item))).collect();
        let mut results = vec![f(0, first)];
        for handle in handles {
            results.push(handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)));
        }
        results
    })
}
