//! The one random-number generator every random process in ubnav takes.
//!
//! A concrete type (not a trait object) keeps model steps inlinable in the solvers' hot loops;
//! Xoshiro256++ is fast, statistically strong and, unlike `rand::rngs::SmallRng`, guaranteed to
//! produce the same stream across crate versions, which seeded reproducibility needs.

use rand::{Rng as _, RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

pub type Rng = rand_xoshiro::Xoshiro256PlusPlus;

/// A generator seeded from a 64-bit seed.
pub fn seeded(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// A standard normal deviate.
#[inline]
pub fn standard_normal(rng: &mut Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// The correlation over `seconds` of a first-order Gauss–Markov process whose correlation time
/// is `tau` (s): `exp(−seconds/τ)`, and 0 for a white process (`tau` = 0).
pub fn gauss_markov_correlation(seconds: f64, tau: f64) -> f64 {
    if tau > 0.0 { (-seconds / tau).exp() } else { 0.0 }
}

/// A stationary first-order Gauss–Markov process of standard deviation `sd` one step on from
/// `value`, `correlation` being its correlation over the step: the spread stays `sd`.
#[inline]
pub fn gauss_markov(value: f64, correlation: f64, sd: f64, rng: &mut Rng) -> f64 {
    correlation * value + sd * (1.0 - correlation * correlation).sqrt() * standard_normal(rng)
}

/// What is wrong with the parameters of a normal distribution, if anything: a mean that is not
/// finite or a standard deviation that is negative or not finite would give NaN or ±inf draws.
pub fn normal_problem(mean: f64, sd: f64) -> Option<String> {
    if !mean.is_finite() {
        Some(format!("mean must be a finite number, got {mean}"))
    } else if !(sd.is_finite() && sd >= 0.0) {
        Some(format!("sd must be a finite number >= 0, got {sd}"))
    } else {
        None
    }
}

/// A uniform deviate in `[0, 1)`.
#[inline]
pub fn uniform(rng: &mut Rng) -> f64 {
    rng.random::<f64>()
}

/// A uniform 64-bit word, e.g. a seed for a derived generator.
#[inline]
pub fn next_u64(rng: &mut Rng) -> u64 {
    rand::Rng::next_u64(rng)
}

/// A uniform index in `0..n` (`n > 0`).
#[inline]
pub fn index(rng: &mut Rng, n: usize) -> usize {
    rng.random_range(0..n)
}

/// A uniform index in `0..n` (`n > 0`), exact (Lemire's multiply-and-reject on 32 bits), with
/// one 64-bit draw in all but a vanishing fraction of calls: about three times cheaper than
/// [`index`] (rand's `random_range`), which matters in rollouts where it runs every step.
#[inline(always)]
pub fn uniform_index(rng: &mut Rng, n: usize) -> usize {
    if n > u32::MAX as usize {
        return index(rng, n);
    }
    let n = n as u32;
    let mut m = u64::from(rng.next_u32()) * u64::from(n);
    if (m as u32) < n {
        let threshold = n.wrapping_neg() % n;
        while (m as u32) < threshold {
            m = u64::from(rng.next_u32()) * u64::from(n);
        }
    }
    (m >> 32) as usize
}

/// A normal deviate with mean 0 and standard deviation `sd`, restricted to `(-limit, limit)` by
/// rejection. `limit` must be positive; a zero `sd` gives 0.
#[inline]
pub fn truncated_normal(rng: &mut Rng, sd: f64, limit: f64) -> f64 {
    if sd == 0.0 {
        return 0.0;
    }
    // Rejection is exact; when the limit is tight against sd (acceptance below ~10%),
    // fall back to uniform sampling inside the bound so the draw always terminates quickly.
    if limit / sd < 0.125 {
        return (2.0 * uniform(rng) - 1.0) * limit;
    }
    loop {
        let x = sd * standard_normal(rng);
        if x.abs() < limit {
            return x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream() {
        let mut a = seeded(7);
        let mut b = seeded(7);
        for _ in 0..100 {
            assert_eq!(uniform(&mut a).to_bits(), uniform(&mut b).to_bits());
        }
    }

    #[test]
    fn truncated_normal_respects_bounds_and_spread() {
        let mut rng = seeded(1);
        let n = 200_000;
        let (sd, limit) = (1.0, 2.0);
        let draws: Vec<f64> = (0..n).map(|_| truncated_normal(&mut rng, sd, limit)).collect();
        assert!(draws.iter().all(|x| x.abs() < limit));
        let mean = draws.iter().sum::<f64>() / n as f64;
        let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // Variance of N(0,1) truncated to (-2, 2): 1 - 2·2·φ(2)/(2Φ(2)-1) = 0.7737.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 0.7737).abs() < 0.01, "variance {var}");
    }

    #[test]
    fn a_gauss_markov_step_keeps_the_correlated_part_and_the_spread() {
        // From 1 with correlation 0.6 and sd 0.5: mean 0.6, sd 0.5·√(1 − 0.36) = 0.4.
        let mut rng = seeded(5);
        let n = 200_000;
        let draws: Vec<f64> = (0..n).map(|_| gauss_markov(1.0, 0.6, 0.5, &mut rng)).collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let sd = (draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mean - 0.6).abs() < 0.005 && (sd - 0.4).abs() < 0.005, "{mean} ± {sd}");
        assert_eq!((gauss_markov_correlation(2.0, 0.0), gauss_markov_correlation(2.0, 4.0)), (0.0, (-0.5f64).exp()));
    }

    #[test]
    fn uniform_index_is_uniform() {
        let mut rng = seeded(3);
        for n in [1usize, 2, 3, 7, 13] {
            let mut counts = vec![0usize; n];
            let draws = 13_000 * n;
            for _ in 0..draws {
                counts[uniform_index(&mut rng, n)] += 1;
            }
            // Each count is Binomial(draws, 1/n): within 5 standard deviations.
            let sd = (draws as f64 * (1.0 / n as f64) * (1.0 - 1.0 / n as f64)).sqrt();
            assert!(counts.iter().all(|&c| (c as f64 - 13_000.0).abs() <= 5.0 * sd + 1e-9), "{n}: {counts:?}");
        }
    }
}
