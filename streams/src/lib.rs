//! Counter-based random numbers: every random number of a run is a pure function of
//! (seed, step, index or pair, stream, draw). Results therefore do not depend on the number
//! of threads or on the order in which pairs are visited, both members of a pair draw the
//! same sample (equal and opposite random forces) without sharing state, and the step count
//! is the streams' whole state (a checkpoint needs nothing else). One home for the cell's
//! DPD and membrane noise (`cell_proc::noise`) and the plasma's fluctuating stress
//! (`fluid_proc::fluctuations`); each user names its own stream tags.

/// SplitMix64 finaliser: a bijective 64-bit mixer with good avalanche.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a stream key: seed, step, the unordered pair (i, j) and a stream tag.
#[inline]
pub fn key(seed: u64, step: u64, i: usize, j: usize, stream: u64) -> u64 {
    pair_key(step_key(seed, step, stream), i, j)
}

/// The part of [`key`] that (seed, step, stream) fix: a pair loop computes it once and
/// draws each pair's key with [`pair_key`] (the same value as [`key`], two mixes fewer).
#[inline]
pub fn step_key(seed: u64, step: u64, stream: u64) -> u64 {
    mix64(mix64(seed ^ stream.wrapping_mul(0xD6E8_FEB8_6659_FD93)) ^ step)
}

/// [`key`] of the unordered pair (i, j) from its [`step_key`].
#[inline]
pub fn pair_key(step_key: u64, i: usize, j: usize) -> u64 {
    let (a, b) = if i < j { (i, j) } else { (j, i) };
    mix64(mix64(step_key ^ a as u64) ^ ((b as u64) << 1 | 1))
}

/// Uniform sample in the open interval (0, 1) from the `k`-th draw of `key`.
#[inline]
pub fn uniform(key: u64, k: u64) -> f64 {
    let bits = mix64(key.wrapping_add(k.wrapping_mul(0x9E37_79B9_7F4A_7C15))) >> 11;
    (bits as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// Uniform sample with zero mean and unit variance (on ±√3): the cheap DPD choice
/// (Groot & Warren 1997 show it is equivalent to a Gaussian for DPD).
#[inline]
pub fn unit_uniform(key: u64, k: u64) -> f64 {
    (2.0 * uniform(key, k) - 1.0) * 3f64.sqrt()
}

/// Standard normal sample (Box–Muller on draws 2k and 2k+1).
#[inline]
pub fn gaussian(key: u64, k: u64) -> f64 {
    let u1 = uniform(key, 2 * k);
    let u2 = uniform(key, 2 * k + 1);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_keep_their_values() {
        // Computed by an independent Python transcription of the SplitMix64 chain (seed and
        // stream, step, the smaller index, the larger one): a run's random numbers, and so its
        // checkpoints' continuation, must not change with a refactoring of the hashing.
        for (seed, step, i, j, stream, want) in [
            (7, 3, 10, 20, 1, 0xa989_e5b5_37ee_42cc_u64),
            (0, 0, 0, 0, 0, 0x2a4f_111b_3be5_7715),
            (123_456_789, 1 << 40, 99_999, 5, 0x5EED, 0x5a3f_f9f4_a753_2d82),
        ] {
            assert_eq!(key(seed, step, i, j, stream), want);
            assert_eq!(pair_key(step_key(seed, step, stream), j, i), want);
        }
    }

    #[test]
    fn pair_key_is_symmetric_and_gaussian_has_unit_moments() {
        assert_eq!(key(7, 3, 10, 20, 1), key(7, 3, 20, 10, 1));
        assert_ne!(key(7, 3, 10, 20, 1), key(7, 4, 10, 20, 1));
        let n = 200_000;
        let (mut m1, mut m2, mut u2) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let g = gaussian(key(1, 0, i, i + 1, 0), 0);
            let u = unit_uniform(key(1, 0, i, i + 1, 0), 5);
            m1 += g;
            m2 += g * g;
            u2 += u * u;
        }
        let (m1, m2, u2) = (m1 / n as f64, m2 / n as f64, u2 / n as f64);
        assert!(m1.abs() < 0.01, "mean {m1}");
        assert!((m2 - 1.0).abs() < 0.01, "variance {m2}");
        assert!((u2 - 1.0).abs() < 0.01, "uniform variance {u2}");
    }
}
