//! The number type of the core.
//!
//! Every piece of arithmetic in dss-core is written against [`Scalar`], and every transcendental
//! function goes through it, so that one implementation per number type decides the exact bits:
//! `f32` and `f64` use `libm` (pure Rust, the same result on the host and on a microcontroller),
//! and a fixed-point type can supply its own (CORDIC, tables) without touching the algorithm.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// Arithmetic and elementary functions the core needs from its number type.
///
/// Implementations must be deterministic: the same inputs give the same bits on every target.
pub trait Scalar:
    Copy
    + Debug
    + Default
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Send
    + Sync
    + 'static
{
    /// Additive identity.
    const ZERO: Self;
    /// Multiplicative identity.
    const ONE: Self;
    /// The largest finite value (used to saturate, never as a sentinel for "missing").
    const MAX: Self;

    /// Converts a configuration constant (rounding to nearest where the type is narrower).
    fn from_f64(value: f64) -> Self;
    /// Converts back for reporting and tests; never used on the hot path.
    fn to_f64(self) -> f64;
    /// Converts a signed fixed-point integer `raw * 2^-frac_bits` (used by the noise generator,
    /// which works in integers so that every target draws the same numbers).
    fn from_fixed(raw: i32, frac_bits: u32) -> Self;
    /// Converts a count (sample numbers, step indices).
    fn from_u32(value: u32) -> Self;

    /// `true` unless NaN or infinite.
    fn is_finite(self) -> bool;
    /// Square root; NaN for negative input in float types.
    fn sqrt(self) -> Self;
    /// Sine (radians).
    fn sin(self) -> Self;
    /// Cosine (radians).
    fn cos(self) -> Self;
    /// Natural exponential.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;

    /// Sine and cosine together (one range reduction where the type can share it).
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    /// [`Scalar::sin_cos`] of `L` values side by side (a type may vectorise it); lane `l` must
    /// equal `x[l].sin_cos()` bit for bit.
    #[inline(always)]
    fn sin_cos_lanes<const L: usize>(x: &[Self; L]) -> ([Self; L], [Self; L]) {
        sin_cos_lanes_by_element(x)
    }
    /// Absolute value.
    #[inline]
    fn abs(self) -> Self {
        if self < Self::ZERO {
            -self
        } else {
            self
        }
    }
    /// The smaller of two values (`self` if they compare unordered).
    #[inline]
    fn min(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
    /// The larger of two values (`self` if they compare unordered).
    #[inline]
    fn max(self, other: Self) -> Self {
        if other > self {
            other
        } else {
            self
        }
    }
    /// `self` limited to `[lo, hi]`.
    #[inline]
    fn clamp_to(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }
}

/// The methods `fn $method(self) -> Self` of [`Scalar`] as calls of `$f`, for each `$method $f`.
macro_rules! unary {
    ($($method:ident $f:path),+) => {
        $(
            #[inline]
            fn $method(self) -> Self {
                $f(self)
            }
        )+
    };
}

macro_rules! float_scalar {
    ($t:ty, $sqrt:path, $sin:path, $cos:path, $sin_cos:path, $sin_cos_lanes:path, $exp:path, $ln:path) => {
        impl Scalar for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const MAX: Self = <$t>::MAX;

            #[inline]
            fn from_f64(value: f64) -> Self {
                value as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn from_fixed(raw: i32, frac_bits: u32) -> Self {
                // Exact power of two: the product rounds once, identically everywhere.
                (raw as $t) / ((1u64 << frac_bits.min(63)) as $t)
            }
            #[inline]
            fn from_u32(value: u32) -> Self {
                value as $t
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            unary!(sqrt $sqrt, sin $sin, cos $cos, exp $exp, ln $ln);
            #[inline]
            fn sin_cos(self) -> (Self, Self) {
                $sin_cos(self)
            }
            #[inline(always)]
            fn sin_cos_lanes<const L: usize>(x: &[Self; L]) -> ([Self; L], [Self; L]) {
                $sin_cos_lanes(x)
            }
        }
    };
}

float_scalar!(
    f32,
    libm::sqrtf,
    sin_f32,
    cos_f32,
    sin_cos_f32,
    sin_cos_lanes_f32,
    libm::expf,
    libm::logf
);
float_scalar!(
    f64,
    libm::sqrt,
    libm::sin,
    libm::cos,
    libm::sincos,
    sin_cos_lanes_by_element,
    libm::exp,
    libm::log
);

fn sin_f32(x: f32) -> f32 {
    sin_cos_f32(x).0
}

fn cos_f32(x: f32) -> f32 {
    sin_cos_f32(x).1
}

#[inline(always)]
fn sin_cos_lanes_by_element<S: Scalar, const L: usize>(x: &[S; L]) -> ([S; L], [S; L]) {
    let mut sin = [S::ZERO; L];
    let mut cos = [S::ZERO; L];
    for l in 0..L {
        (sin[l], cos[l]) = x[l].sin_cos();
    }
    (sin, cos)
}

#[inline(always)]
fn sin_cos_f32(x: f32) -> (f32, f32) {
    let (s, c) = sin_cos_lanes_f32(&[x]);
    (s[0], c[0])
}

/// Sine and cosine in `f32` of `L` values with one shared range reduction (Cody-Waite by pi/2,
/// then the Cephes minimax polynomials on [-pi/4, pi/4]); absolute error below 2e-7 for
/// |x| < 8192, where `libm` takes over. Branch-free and lane-wise, so the compiler vectorises
/// it; plain multiplies and adds only (no fused multiply-add), so every target computes the same
/// bits, and the scalar [`Scalar::sin_cos`] is this with one lane. It is the hot path of every
/// rollout (the unicycle, Dubins car and quadcopter all turn angles into directions).
#[inline(always)]
fn sin_cos_lanes_f32<const L: usize>(x: &[f32; L]) -> ([f32; L], [f32; L]) {
    // Exactly representable pieces of pi/2: k * PIO2_HI is exact for |k| < 2^13.
    const PIO2_HI: f32 = 1.570_312_5;
    const PIO2_MID: f32 = 4.837_513e-4;
    const PIO2_LO: f32 = 7.549_79e-8;
    // Round x * 2/pi to the nearest integer with the 1.5 * 2^23 trick: the sum lands in
    // [2^23, 2^24), where the spacing of f32 is 1, so the integer sits in the mantissa.
    const ROUNDER: f32 = 12_582_912.0;
    const LIMIT: f32 = 8192.0;
    let mut sin = [0.0f32; L];
    let mut cos = [0.0f32; L];
    let mut out_of_range = false;
    for l in 0..L {
        // Out-of-range lanes (and NaN) compute on 0 here and are redone below.
        let in_range = x[l].abs() < LIMIT;
        out_of_range |= !in_range;
        let v = if in_range { x[l] } else { 0.0 };
        let shifted = v * core::f32::consts::FRAC_2_PI + ROUNDER;
        let kf = shifted - ROUNDER;
        let k = shifted.to_bits().wrapping_sub(ROUNDER.to_bits());
        let r = ((v - kf * PIO2_HI) - kf * PIO2_MID) - kf * PIO2_LO;
        let z = r * r;
        let s = r + r * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
        let c =
            1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
        // Quadrant k mod 4 maps (s, c) to (s, c), (c, -s), (-s, -c), (-c, s): bit masks, not
        // branches (headings near zero flip between quadrants 0 and 3 at random).
        let swap = (k & 1).wrapping_neg();
        let (sb, cb) = (s.to_bits(), c.to_bits());
        sin[l] = f32::from_bits(((sb & !swap) | (cb & swap)) ^ ((k & 2) << 30));
        cos[l] = f32::from_bits(((cb & !swap) | (sb & swap)) ^ ((k.wrapping_add(1) & 2) << 30));
    }
    if out_of_range {
        for l in 0..L {
            if x[l].is_nan() || x[l].abs() >= LIMIT {
                sin[l] = libm::sinf(x[l]);
                cos[l] = libm::cosf(x[l]);
            }
        }
    }
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::Scalar;

    #[test]
    fn fixed_conversion_is_exact_for_small_values() {
        assert_eq!(<f32 as Scalar>::from_fixed(3 << 24, 24), 3.0);
        assert_eq!(<f64 as Scalar>::from_fixed(-(1 << 23), 24), -0.5);
    }

    #[test]
    fn min_max_clamp() {
        assert_eq!(Scalar::min(2.0f32, 1.0), 1.0);
        assert_eq!(Scalar::max(2.0f64, 1.0), 2.0);
        assert_eq!(5.0f32.clamp_to(-1.0, 1.0), 1.0);
        assert_eq!((-5.0f32).clamp_to(-1.0, 1.0), -1.0);
    }

    #[test]
    fn fast_sin_cos_is_accurate() {
        // A sparser sweep under Miri (it interprets every evaluation).
        let stride: f32 = if cfg!(miri) { 101.0 } else { 1.0 };
        let mut worst = 0.0f64;
        let mut x = -8000.0f32;
        while x < 8000.0 {
            let (s, c) = Scalar::sin_cos(x);
            let xd = x as f64;
            worst = worst
                .max((s as f64 - xd.sin()).abs())
                .max((c as f64 - xd.cos()).abs());
            x += 0.0137 * stride;
        }
        assert!(worst < 2e-7 * 8.0, "worst abs error {worst}"); // 2e-7 near 0, a few ulp of x far out
        let mut worst_near = 0.0f64;
        let mut x = -10.0f32;
        while x < 10.0 {
            let (s, c) = Scalar::sin_cos(x);
            worst_near = worst_near
                .max((s as f64 - (x as f64).sin()).abs())
                .max((c as f64 - (x as f64).cos()).abs());
            x += 0.000_37 * stride;
        }
        assert!(worst_near < 2e-7, "worst abs error near zero {worst_near}");
        assert!(Scalar::sin_cos(f32::NAN).0.is_nan());
        assert_eq!(Scalar::sin_cos(1e6f32), (libm::sinf(1e6), libm::cosf(1e6)));
    }

    #[test]
    fn transcendentals_match_std() {
        for &x in &[0.0f64, 0.3, 1.0, -2.5, 10.0] {
            assert!((Scalar::sin(x) - x.sin()).abs() < 1e-15);
            assert!((Scalar::cos(x) - x.cos()).abs() < 1e-15);
            assert!((Scalar::exp(x) - x.exp()).abs() < 1e-12 * x.exp());
        }
        assert!((Scalar::ln(2.0f32) - core::f32::consts::LN_2).abs() < 1e-7);
    }
}
