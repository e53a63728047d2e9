//! Counter-based Gaussian noise streams.
//!
//! Every random draw of the core comes from a PCG stream keyed by
//! (seed, agent, tick, ADMM round, SS iteration, sample): PCG-RXS-M-XS 32/32, the PCG family's
//! 32-bit-state member (O'Neill 2014, `pcg32_once_insecure` in the C library), with the state and
//! the odd increment both drawn from the key. Its period (2^32) is far beyond the few hundred
//! numbers a sample draws per iteration; being all 32-bit it vectorises across lanes on AVX2
//! and is one multiply per draw on a Cortex-M (a 64-bit-state generator needs 64-bit multiplies,
//! emulated on both). A stream can be re-created at any time from its key, which is what lets
//! the stochastic search regenerate a sample's noise in its second pass instead of storing
//! `M x H x NU` numbers, and what makes a swarm run independent of the order (or thread) in
//! which agents and samples are evaluated.
//!
//! Normals are made from one 32-bit draw each, in 32-bit integers only and without a table, so
//! that the lanes of a chunk vectorise: the four bytes of the draw are summed (an Irwin-Hall
//! variate of order 4, centred: c in -510..=510) and bent by an odd cubic, z = c (a + b c^2),
//! whose two constants make the variance and the fourth moment those of N(0, 1). Exact over the
//! 2^32 inputs: mean 0, variance 1 - 4e-6, fourth moment 3 + 2e-6, P(|z| > 2) = 4.76 % (normal
//! 4.55 %), P(|z| > 3) = 0.24 % (0.27 %), largest value 4.04, Kolmogorov distance to N(0, 1)
//! 0.0032. The result is the same on every target and for every number type (fixed point
//! included). Tests check the exact moments, the sampled moments and tails, and monotonicity.
//! (A quantile table would need per-lane lookups, which do not vectorise.)

use crate::scalar::Scalar;
use rand_core::{utils, Infallible, TryRng};

/// Fractional bits of [`standard_normal_q24`].
pub const NORMAL_FRAC_BITS: u32 = 24;

/// Identifies one family of noise streams: all samples of one SS iteration of one agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct NoiseKey {
    /// Run seed.
    pub seed: u64,
    /// Agent id.
    pub agent: u32,
    /// MPC tick (control step).
    pub tick: u32,
    /// ADMM round within the tick (0 for single-agent MPC).
    pub round: u32,
    /// SS iteration within the round.
    pub iteration: u32,
}

impl NoiseKey {
    /// Key for `seed` with every counter at zero.
    pub const fn new(seed: u64) -> Self {
        Self {
            seed,
            agent: 0,
            tick: 0,
            round: 0,
            iteration: 0,
        }
    }

    /// The same key for another SS iteration.
    pub const fn with_iteration(self, iteration: u32) -> Self {
        Self { iteration, ..self }
    }

    /// A 64-bit digest of the key; every field changes it.
    pub const fn digest(&self) -> u64 {
        let mut h = mix64(self.seed ^ 0x6473_732d_6e6f_6973);
        h = mix64(h ^ self.agent as u64);
        h = mix64(h ^ ((self.tick as u64) << 32 | self.round as u64));
        mix64(h ^ self.iteration as u64)
    }

    /// The noise stream of one sample.
    pub fn stream(&self, sample: u32) -> NoiseStream {
        NoiseStream::from_digest(self.digest(), sample)
    }
}

/// SplitMix64's finaliser: a bijective 64-bit mixer.
pub const fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The LCG multiplier of 32-bit PCG.
const PCG_MULTIPLIER: u32 = 747_796_405;
/// The multiplier of the RXS-M-XS output permutation.
const RXS_M_XS_MULTIPLIER: u32 = 277_803_737;

/// State and odd increment of the stream of `sample` under a key digest: one 64-bit mix gives
/// both, then one LCG step (as PCG's seeding) moves the state away from the mixed value.
#[inline(always)]
fn pcg_seed(digest: u64, sample: u32) -> (u32, u32) {
    let mixed = mix64(digest.wrapping_add((sample as u64).wrapping_mul(0xD1B5_4A32_D192_ED03)));
    let increment = (mixed >> 32) as u32 | 1;
    let state = (mixed as u32)
        .wrapping_add(increment)
        .wrapping_mul(PCG_MULTIPLIER)
        .wrapping_add(increment);
    (state, increment)
}

/// One PCG-RXS-M-XS 32/32 draw: the output of the current state, then one LCG step.
#[inline(always)]
fn pcg_next(state: &mut u32, increment: u32) -> u32 {
    let old = *state;
    *state = old.wrapping_mul(PCG_MULTIPLIER).wrapping_add(increment);
    let word = ((old >> ((old >> 28) + 4)) ^ old).wrapping_mul(RXS_M_XS_MULTIPLIER);
    (word >> 22) ^ word
}

/// One sample's stream of standard normals; also a `rand_core` generator of its raw draws.
#[derive(Clone, Debug)]
pub struct NoiseStream {
    state: u32,
    increment: u32,
}

impl NoiseStream {
    /// The stream of `sample` under a key digest (see [`NoiseKey::digest`]); hoisting the digest
    /// out of the sample loop saves four mixes per sample.
    #[inline]
    pub fn from_digest(digest: u64, sample: u32) -> Self {
        let (state, increment) = pcg_seed(digest, sample);
        Self { state, increment }
    }

    /// Next raw 32-bit draw.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        pcg_next(&mut self.state, self.increment)
    }

    /// Next standard normal in Q8.24.
    #[inline]
    pub fn next_q24(&mut self) -> i32 {
        standard_normal_q24(self.next_u32())
    }

    /// Next standard normal in the scalar type.
    #[inline]
    pub fn next_normal<S: Scalar>(&mut self) -> S {
        S::from_fixed(self.next_q24(), NORMAL_FRAC_BITS)
    }
}

impl TryRng for NoiseStream {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok(self.next_u32())
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        utils::next_u64_via_u32(self)
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        utils::fill_bytes_via_next_word(dst, || self.try_next_u32())
    }
}

/// `LANES` consecutive samples' streams side by side (structure of arrays), so that one call
/// advances all of them and the compiler can vectorise across samples. Lane `l` produces exactly
/// the numbers of `NoiseStream::from_digest(digest, first + l)` (a test holds the two together).
#[derive(Clone, Debug)]
pub struct LaneStreams<const LANES: usize> {
    state: [u32; LANES],
    increment: [u32; LANES],
}

impl<const LANES: usize> LaneStreams<LANES> {
    /// The streams of samples `first .. first + LANES` under a key digest.
    #[inline]
    pub fn new(digest: u64, first: u32) -> Self {
        let mut state = [0u32; LANES];
        let mut increment = [0u32; LANES];
        for l in 0..LANES {
            (state[l], increment[l]) = pcg_seed(digest, first.wrapping_add(l as u32));
        }
        Self { state, increment }
    }

    /// The streams of the given samples, one per lane (in any order, repeats allowed): the
    /// second pass of a search regenerates only the samples that carry weight.
    #[inline]
    pub fn of_samples(digest: u64, samples: &[u32; LANES]) -> Self {
        let mut state = [0u32; LANES];
        let mut increment = [0u32; LANES];
        for l in 0..LANES {
            (state[l], increment[l]) = pcg_seed(digest, samples[l]);
        }
        Self { state, increment }
    }

    /// Next raw 32-bit draw of every lane.
    #[inline(always)]
    pub fn next_u32(&mut self) -> [u32; LANES] {
        let mut out = [0u32; LANES];
        for l in 0..LANES {
            out[l] = pcg_next(&mut self.state[l], self.increment[l]);
        }
        out
    }

    /// Next standard normal of every lane, in Q8.24.
    #[inline(always)]
    pub fn next_q24(&mut self) -> [i32; LANES] {
        // A loop, not `array::map`: the map was left out of line (a call per draw).
        let bits = self.next_u32();
        let mut out = [0i32; LANES];
        for l in 0..LANES {
            out[l] = standard_normal_q24(bits[l]);
        }
        out
    }
}

/// `a` of [`standard_normal_q24`] in Q8.24 per unit of the centred byte sum.
const NORMAL_LINEAR: i32 = 107_727;
/// `b` of [`standard_normal_q24`], in units of 2^-16 of Q8.24 per cubed unit of the byte sum.
const NORMAL_CUBIC: u32 = 6_349;

/// Maps 32 uniform bits to a standard normal in Q8.24 (see the module docs).
#[inline(always)]
pub fn standard_normal_q24(bits: u32) -> i32 {
    // Byte sum by pairs: two 16-bit sums side by side, then their sum (at most 1020).
    let pairs = (bits & 0x00FF_00FF) + ((bits >> 8) & 0x00FF_00FF);
    let centred = ((pairs & 0xFFFF) + (pairs >> 16)) as i32 - 510;
    // centred^2 <= 260,100, times NORMAL_CUBIC < 2^31; the slope times 510 < 2^27: no overflow.
    let square = (centred * centred) as u32;
    let slope = NORMAL_LINEAR + ((square * NORMAL_CUBIC) >> 16) as i32;
    centred * slope
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every value of the generator with its probability: the byte sum's counts out of 2^32.
    fn exact_distribution() -> impl Iterator<Item = (f64, f64)> {
        let mut counts = [0u64; 1021];
        counts[..256].fill(1);
        for _ in 0..3 {
            let previous = counts;
            counts = [0; 1021];
            for (sum, &n) in previous.iter().enumerate().filter(|(_, n)| **n > 0) {
                for byte in 0..256 {
                    counts[sum + byte] += n;
                }
            }
        }
        counts.into_iter().enumerate().map(|(sum, n)| {
            // A draw whose byte sum is `sum`: the low byte carries all of it up to 255.
            let bits = (sum.min(255)
                | (sum.saturating_sub(255).min(255) << 8)
                | (sum.saturating_sub(510).min(255) << 16)
                | (sum.saturating_sub(765) << 24)) as u32;
            let z = standard_normal_q24(bits) as f64 / 16777216.0;
            (z, n as f64 / 4294967296.0)
        })
    }

    #[test]
    fn exact_moments_are_standard() {
        let (mut mass, mut mean, mut second, mut fourth, mut beyond2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (z, p) in exact_distribution() {
            mass += p;
            mean += p * z;
            second += p * z * z;
            fourth += p * z * z * z * z;
            if z.abs() > 2.0 {
                beyond2 += p;
            }
        }
        assert!((mass - 1.0).abs() < 1e-12, "mass {mass}");
        assert!(mean.abs() < 1e-9, "mean {mean}");
        assert!((second - 1.0).abs() < 1e-5, "variance {second}");
        assert!((fourth - 3.0).abs() < 1e-4, "fourth moment {fourth}");
        assert!((beyond2 - 0.0455).abs() < 0.003, "P(|z| > 2) = {beyond2}");
    }

    #[test]
    fn values_rise_with_the_byte_sum() {
        let values: [f64; 1021] = {
            let mut v = [0.0; 1021];
            for (slot, (z, _)) in v.iter_mut().zip(exact_distribution()) {
                *slot = z;
            }
            v
        };
        assert!(values.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(values[510], 0.0);
        assert_eq!(values[0], -values[1020]);
    }

    #[test]
    // Miri: 400,000 draws (the statistics need them), minutes in the interpreter.
    #[cfg_attr(miri, ignore)]
    fn sampled_moments_and_tails() {
        let mut stream = NoiseKey::new(7).stream(3);
        let n = 400_000;
        let (mut s1, mut s2, mut s4, mut beyond2) = (0.0f64, 0.0f64, 0.0f64, 0u32);
        for _ in 0..n {
            let z: f64 = stream.next_normal();
            s1 += z;
            s2 += z * z;
            s4 += z * z * z * z;
            if z.abs() > 2.0 {
                beyond2 += 1;
            }
        }
        let n = n as f64;
        let mean = s1 / n;
        let var = s2 / n - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        assert!((s4 / n - 3.0).abs() < 0.1, "fourth moment {}", s4 / n);
        let tail = beyond2 as f64 / n;
        assert!((tail - 0.0455).abs() < 0.003, "P(|z| > 2) = {tail}");
    }

    #[test]
    fn streams_replay_and_differ() {
        let key = NoiseKey {
            seed: 1,
            agent: 2,
            tick: 3,
            round: 4,
            iteration: 5,
        };
        let a: [i32; 8] = core::array::from_fn({
            let mut s = key.stream(9);
            move |_| s.next_q24()
        });
        let b: [i32; 8] = core::array::from_fn({
            let mut s = key.stream(9);
            move |_| s.next_q24()
        });
        assert_eq!(a, b);
        for other in [
            NoiseKey { seed: 2, ..key },
            NoiseKey { agent: 3, ..key },
            NoiseKey { tick: 4, ..key },
            NoiseKey { round: 5, ..key },
            NoiseKey {
                iteration: 6,
                ..key
            },
        ] {
            let c: [i32; 8] = core::array::from_fn({
                let mut s = other.stream(9);
                move |_| s.next_q24()
            });
            assert_ne!(a, c, "{other:?}");
        }
        let mut s = key.stream(10);
        let d: [i32; 8] = core::array::from_fn(|_| s.next_q24());
        assert_ne!(a, d);
    }

    #[test]
    fn lane_streams_match_the_scalar_streams() {
        let digest = NoiseKey::new(42).with_iteration(3).digest();
        let mut lanes = LaneStreams::<8>::new(digest, 16);
        let mut scalar: [NoiseStream; 8] =
            core::array::from_fn(|l| NoiseStream::from_digest(digest, 16 + l as u32));
        for _ in 0..100 {
            let batch = lanes.next_q24();
            for l in 0..8 {
                assert_eq!(batch[l], scalar[l].next_q24());
            }
        }
        // Any samples, in any lane: each lane is that sample's stream.
        let picked = [7u32, 0, 1023, 7, 40, 41, 2, 900];
        let mut lanes = LaneStreams::<8>::of_samples(digest, &picked);
        let mut scalar = picked.map(|m| NoiseStream::from_digest(digest, m));
        for _ in 0..100 {
            let batch = lanes.next_q24();
            for l in 0..8 {
                assert_eq!(batch[l], scalar[l].next_q24());
            }
        }
    }

    #[test]
    fn rand_core_interface_gives_the_stream_draws() {
        use rand_core::Rng;
        let mut a = NoiseKey::new(5).stream(1);
        let mut b = a.clone();
        let (x, y) = (b.next_u32(), b.next_u32());
        assert_eq!(Rng::next_u64(&mut a), (y as u64) << 32 | x as u64);
        let mut bytes = [0u8; 6];
        a.fill_bytes(&mut bytes);
        let (x, y) = (b.next_u32().to_le_bytes(), b.next_u32().to_le_bytes());
        assert_eq!(bytes, [x[0], x[1], x[2], x[3], y[0], y[1]]);
    }

    #[test]
    fn extremes_are_bounded() {
        assert_eq!(standard_normal_q24(0x7F7F_8080), 0);
        let top = standard_normal_q24(0xFFFF_FFFF);
        let bottom = standard_normal_q24(0);
        assert_eq!(top, -bottom);
        assert!(top > 4 << 24 && top < 5 << 24, "{top}");
    }
}
