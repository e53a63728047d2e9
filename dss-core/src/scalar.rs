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

macro_rules! float_scalar {
    ($t:ty, $sqrt:path, $sin:path, $cos:path, $exp:path, $ln:path) => {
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
            #[inline]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline]
            fn sin(self) -> Self {
                $sin(self)
            }
            #[inline]
            fn cos(self) -> Self {
                $cos(self)
            }
            #[inline]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline]
            fn ln(self) -> Self {
                $ln(self)
            }
        }
    };
}

float_scalar!(f32, libm::sqrtf, libm::sinf, libm::cosf, libm::expf, libm::logf);
float_scalar!(f64, libm::sqrt, libm::sin, libm::cos, libm::exp, libm::log);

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
    fn transcendentals_match_std() {
        for &x in &[0.0f64, 0.3, 1.0, -2.5, 10.0] {
            assert!((Scalar::sin(x) - x.sin()).abs() < 1e-15);
            assert!((Scalar::cos(x) - x.cos()).abs() < 1e-15);
            assert!((Scalar::exp(x) - x.exp()).abs() < 1e-12 * x.exp());
        }
        assert!((Scalar::ln(2.0f32) - core::f32::consts::LN_2).abs() < 1e-7);
    }
}
