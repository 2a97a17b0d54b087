//! Monte-Carlo sampling of the normalised parameter box `δ ∈ [−1, 1]^k`.
//!
//! Sample `i` of seed `s` is drawn from its own ChaCha8 stream: the generator seeded with
//! `s` and set to stream `i`, so a sample depends only on `(s, i)`, never on the number of
//! threads or the order in which rayon runs the samples. Coordinates are uniform on
//! `[−1, 1]`.

use std::sync::atomic::{AtomicUsize, Ordering};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::uncertain::UncertainSystem;

/// Vertices of `[−1, 1]^k` to start searches from: all `2^k` of them (in binary order, bit
/// `i` set for `δ_i = +1`) when that is at most `max`, otherwise `max` of them drawn as the
/// signs of [`sample_delta`] of seed `seed`.
pub(crate) fn box_vertices(k: usize, max: usize, seed: u64) -> Vec<Vec<f64>> {
    let sign = |b: bool| if b { 1.0 } else { -1.0 };
    if k < 63 && (1u64 << k) as usize <= max {
        (0..1u64 << k)
            .map(|b| (0..k).map(|i| sign((b >> i) & 1 == 1)).collect())
            .collect()
    } else {
        (0..max)
            .map(|i| {
                sample_delta(k, seed, i)
                    .iter()
                    .map(|&d| sign(d >= 0.0))
                    .collect()
            })
            .collect()
    }
}

/// Sample `index` of seed `seed`: `k` values uniform on `[−1, 1]`.
pub fn sample_delta(k: usize, seed: u64, index: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    (0..k).map(|_| rng.random_range(-1.0..=1.0)).collect()
}

/// Evaluates `f(i, δ_i)` on `n` samples `δ_i` of the parameter box of `sys`, in parallel
/// (rayon, in the current thread pool), and returns the results in sample order.
///
/// `progress`, when given, is called after each sample with the number of samples finished
/// so far (calls come from worker threads and may arrive out of order; a progress bar should
/// take the maximum). The samples are those of [`sample_delta`], so the result is the same
/// for any number of threads.
pub fn sample_map<T, F>(
    sys: &UncertainSystem,
    n: usize,
    seed: u64,
    f: F,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Vec<T>
where
    T: Send,
    F: Fn(usize, &[f64]) -> T + Sync,
{
    let k = sys.parameters().len();
    let done = AtomicUsize::new(0);
    (0..n)
        .into_par_iter()
        .map(|i| {
            let delta = sample_delta(k, seed, i);
            let out = f(i, &delta);
            let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = progress {
                p(finished);
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_in_the_box_and_depend_on_seed_and_index() {
        let a = sample_delta(5, 7, 3);
        assert_eq!(a, sample_delta(5, 7, 3));
        assert_ne!(a, sample_delta(5, 7, 4));
        assert_ne!(a, sample_delta(5, 8, 3));
        assert!(a.iter().all(|d| (-1.0..=1.0).contains(d)));
        // The first k values of a longer sample are the same draw.
        assert_eq!(&sample_delta(7, 7, 3)[..5], &a[..]);
    }
}
