//! The random streams of a solver: its own (belief updates, restarts) and one per search
//! thread, each derived from the solver's seed.

use crate::rng::{self, Rng};

/// A solver's own random stream (belief updates, restarts), apart from its trees' streams.
pub(crate) fn solver_rng(seed: u64) -> Rng {
    rng::seeded(derive_seed(seed, u64::MAX))
}

/// One random stream per search thread, reproducible for a seed and thread count.
pub(crate) fn thread_rngs(seed: u64, threads: usize) -> impl Iterator<Item = Rng> {
    (0..threads).map(move |t| rng::seeded(derive_seed(seed, t as u64)))
}

/// An independent 64-bit seed for stream `stream` of a solver seeded with `seed` (SplitMix64
/// finaliser over both).
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_differ() {
        let seeds: std::collections::HashSet<u64> = (0..100).map(|s| derive_seed(42, s)).collect();
        assert_eq!(seeds.len(), 100);
        assert_ne!(derive_seed(1, 0), derive_seed(2, 0));
    }
}
