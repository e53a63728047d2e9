//! Fixed-point number types for the core: [`Fix32`] (Q16.16) and [`Fix64`] (Q32.32).
//!
//! Both are newtypes over the `fixed` crate's [`I16F16`] and [`I32F32`] and implement
//! [`Scalar`] in integers only: no float instruction is executed on the solver's path
//! ([`Scalar::from_f64`] and [`Scalar::to_f64`] are for configuration and reporting).
//!
//! # Arithmetic
//!
//! - **Saturating everywhere.** `+`, `-`, `*`, `/`, negation and every conversion clamp to
//!   `[MIN, MAX]` of the format; nothing wraps and nothing panics, in debug or release.
//!   Division by zero gives `MAX` / `MIN` by the sign of the dividend (0 / 0 is 0).
//! - **Rounding.** Products and quotients are rounded to nearest (the `fixed` crate's own `*`
//!   truncates towards minus infinity, which biases every `dt * v` downwards), conversions
//!   round to nearest.
//! - **Elementary functions**, integer-only and deterministic on every target:
//!   `sin`/`cos` by range reduction with `k = round(2x/pi)` (pi/2 carried with 44 or 62
//!   fractional bits) and Taylor polynomials on `[-pi/4, pi/4]` (Q2.30 for [`Fix32`], Q2.62 for
//!   [`Fix64`]); `exp` as `2^k e^r`, `r in [0, ln 2)`, Taylor in Q2.62; `ln` as
//!   `e ln 2 + 2 atanh((m-1)/(m+1))` in Q2.62; `sqrt` by integer square root, rounded. Each is
//!   within 1-2 units of the last place of the format (tested against `f64`).
//! - **Domain edges**, where floats would give NaN or infinity: `sqrt` of a negative number is
//!   0, `ln` of a non-positive number is `-MAX`, `exp` of a large argument is `MAX`.
//!
//! # What `is_finite`, `MAX` and the exclusion marker mean here
//!
//! A fixed-point value is always a number, so [`Scalar::is_finite`] is always `true`: the
//! search never excludes a sample as "non-finite" ([`crate::SsStatus::rejected_samples`] stays
//! 0) and a cost that overflows the format *saturates at `MAX`* instead of becoming infinite: it
//! ranks as the worst (tied) cost, which is what an infinite float cost's exclusion achieves
//! too. `MAX` is the largest value of the format. In [`crate::ss`]'s `shifted_cost`,
//! `dj == S::MAX` (the float exclusion marker) can only arise for a sample whose cost saturated
//! while the best cost is `<= 0`; it then gets weight 0, the right weight for a saturated cost.
//! `S::MAX * 0.5` is half of `MAX`, rounded up to a power of two (16384 in [`Fix32`], 2^30 in
//! [`Fix64`]), well below `MAX`.
//!
//! # The 1e10 collision penalty
//!
//! The paper's penalty does not fit Q16.16 (max 32768) nor Q32.32 (max 2.1e9):
//! `from_f64(1e10)` saturates to `MAX`, which [`crate::SsConfig::validate`] accepts. Collisions
//! are counted apart from the cost and the best sample is the least (collisions, cost) pair
//! *exactly* (integers, no penalty involved); a sample with more collisions than the best gets
//! `dj = penalty * extra + dc`, which saturates, so `shifted_cost` gives it `MAX / 2` (16384 in
//! [`Fix32`], 1.07e9 in [`Fix64`]). Consequences, each deliberate:
//! - every sample with more collisions than the best ranks behind every sample with the best
//!   collision count as long as cost *differences* stay below `MAX / 2`, which is why the cost
//!   budgets below are set against `MAX / 2`, not `MAX`;
//! - Tsallis and hard CEM give them weight exactly 0 whenever the elite holds a sample with the
//!   best count (as in floats, where `dj >= 1e10 > gamma`); MPPI's `exp(-(MAX/2) / eta)` is 0
//!   for any `eta` below `MAX / 32`;
//! - one extra collision and two tie at `MAX / 2` (floats tell them apart by 1e10). A caller
//!   who wants them ordered sets `collision_penalty` to a fraction of `MAX`, e.g.
//!   `MAX / 64` for up to 32 extra collisions.
//!
//! # Q-format and cost ranges
//!
//! One number type carries states, controls, costs and weights, so the format is set by the
//! widest of them, the cost of one sample (H = 30 steps plus the terminal term), with the
//! paper's weights. Ranges of the single-agent tasks (start 3 m from the goal):
//!
//! | system | states | worst sample cost at the start (H = 30) | fits |
//! |---|---|---|---|
//! | unicycle | \|p\| < 4 m, \|theta\| < 20 rad | 0.8 x 9 x 30 + 10 x 9 + R terms ~ 330 (Tsallis/CEM need differences only) | Q16.16: 330 << 16384 |
//! | Dubins | as unicycle, \|v\| < 3 m/s | 6 x 9 x 31 + speed 1 x 9 x 31 ~ 2000 | Q16.16: 2000 < 16384 |
//! | quadcopter | \|p\| < 4 m, \|v\| < 10, angles < 3 rad, rates < 10 rad/s | Q = 1000 on positions: 1000 x 9 x 30 = 2.7e5, Qf = 100 Q: 9e5, angles and rates up to ~1e6: ~2e6 | Q16.16: no (saturates at 32768); Q32.32: 2e6 << 1.07e9 |
//!
//! - **[`Fix32`] = Q16.16 (`I16F16`)** for the unicycle and the Dubins car. Range +-32768
//!   (cost budget `MAX / 2` = 16384, 8x the Dubins car's worst sample), resolution 1.5e-5:
//!   `dt = 0.02` is held to 2e-4 relative, one Euler step's rounding is 1.5e-5 m, 300 ticks
//!   drift at most ~5 mm. Products need a 32 x 32 -> 64-bit multiply, the cheapest a Cortex-M0
//!   can do; weights in `[0, 1]` keep 16 bits, enough for 1024 samples.
//! - **[`Fix64`] = Q32.32 (`I32F32`)** for the quadcopter: the paper's `Q = 1000` and
//!   `Qf = 100 Q` give sample costs of ~1e6, far beyond a 16-bit integer part; Q32.32 holds
//!   them with a 500x margin (`MAX / 2` = 1.07e9) and keeps 2.3e-10 resolution. It costs
//!   64 x 64 -> 128-bit products (slow on a Cortex-M0; fine on a Cortex-M4 or the host).
//!   Scaling the cost instead (all weights / 1000, MPPI's `eta` / 1000) would keep the
//!   quadcopter in Q16.16 with the same ranking (Tsallis and CEM are invariant to scaling the
//!   cost) but leaves the smallest weights (R = 1e-3) with 6 significant bits; that is a
//!   configuration choice left to the caller, not done here.
//!
//! Per-quantity formats (states in one Q-format, costs in another) would need a second number
//! type in [`Scalar`]'s users; one type per robot keeps the core unchanged.

use crate::scalar::Scalar;
pub use ::fixed::types::{I16F16, I32F32};
use core::cmp::Ordering;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

// ---------------------------------------------------------------------------------------------
// Integer kernels (Q2.62 in i128 unless noted).

const Q62: i128 = 1 << 62;
/// ln 2 in Q2.62.
const LN2_Q62: i128 = 3_196_577_161_300_663_915;
/// pi / 2 in Q2.62.
const PIO2_Q62: i128 = 7_244_019_458_077_122_842;
/// 2 / pi in Q2.62.
const TWO_OVER_PI_Q62: i128 = 2_935_890_503_282_001_226;
/// pi / 2 in Q20.44 (for the 32-bit reduction).
const PIO2_Q44: i64 = 27_633_741_218_861;
/// 2 / pi in Q2.30.
const TWO_OVER_PI_Q30: i64 = 683_565_276;

/// The table `1 / n!` for `n = 0..$len` of type `[$int; $len]`, `$one` standing for 1, each
/// entry rounded to nearest.
macro_rules! inv_factorials {
    ($int:ty, $len:expr, $one:expr) => {{
        let mut t: [$int; $len] = [0; $len];
        let mut fact: $int = 1;
        let mut n = 0;
        while n < $len {
            if n > 0 {
                fact *= n as $int;
            }
            t[n] = ($one + fact / 2) / fact;
            n += 1;
        }
        t
    }};
}

/// `1 / n!` in Q2.62 for `n = 0..=17`.
const INV_FACT_Q62: [i128; 18] = inv_factorials!(i128, 18, Q62);

/// `1 / n!` in Q2.30 for `n = 0..=10`.
const INV_FACT_Q30: [i64; 11] = inv_factorials!(i64, 11, 1i64 << 30);

#[inline(always)]
const fn mul_q62(a: i128, b: i128) -> i128 {
    // |a|, |b| < 2^64 here, so the product fits.
    (a * b + (1 << 61)) >> 62
}

#[inline(always)]
const fn mul_q30(a: i64, b: i64) -> i64 {
    (a * b + (1 << 29)) >> 30
}

/// Rounding arithmetic right shift of an i128 by `s` (0 to 126).
#[inline(always)]
const fn shr_round(v: i128, s: u32) -> i128 {
    if s == 0 {
        v
    } else {
        (v + (1 << (s - 1))) >> s
    }
}

/// `(sin r, cos r)` for `|r| <= pi/4 + small`, in Q2.62 (Taylor to r^15 / r^16: error < 1e-16).
fn sin_cos_poly_q62(r: i128) -> (i128, i128) {
    let z = mul_q62(r, r);
    // sin r = r (1 - z/3! + z^2/5! - ...), Horner over k = 7..0 with sign (-1)^k / (2k+1)!.
    let mut s: i128 = 0;
    let mut c: i128 = 0;
    let mut k = 8usize;
    while k > 0 {
        k -= 1;
        let sign = if k.is_multiple_of(2) { 1 } else { -1 };
        s = sign * INV_FACT_Q62[2 * k + 1] + mul_q62(z, s);
        c = sign * INV_FACT_Q62[2 * k] + mul_q62(z, c);
    }
    (mul_q62(r, s), c)
}

/// Quadrant map: `k mod 4` turns `(sin r, cos r)` into `(sin x, cos x)`.
#[inline(always)]
fn quadrant<T: Copy + Neg<Output = T>>(k: i64, s: T, c: T) -> (T, T) {
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `(sin x, cos x)` of `x = raw * 2^-32` (any i64), in Q32.32.
fn sin_cos_q32(raw: i64) -> (i64, i64) {
    let x = raw as i128;
    // k = round(x * 2/pi): Q32 * Q62 = Q94 (|x * 2/pi| < 2^125, fits).
    let k = shr_round(x * TWO_OVER_PI_Q62, 94);
    // r = x - k pi/2 in Q62 (|x| << 30 < 2^94 and |k pi/2| < 2^94).
    let r = (x << 30) - k * PIO2_Q62;
    let (s, c) = sin_cos_poly_q62(r);
    let (s, c) = (shr_round(s, 30) as i64, shr_round(c, 30) as i64);
    quadrant(k as i64, s, c)
}

/// `(sin x, cos x)` of `x = raw * 2^-16` (any i32), in Q16.16, with i64 arithmetic only.
#[inline]
fn sin_cos_q16(raw: i32) -> (i32, i32) {
    let x = raw as i64;
    // k = round(x * 2/pi): Q16 * Q30 = Q46; |k| < 20861.
    let k = (x * TWO_OVER_PI_Q30 + (1 << 45)) >> 46;
    // r = x - k pi/2 in Q44: |x| << 28 < 2^59, |k pi/2| < 2^60.
    let r44 = (x << 28) - k * PIO2_Q44;
    let r = (r44 + (1 << 13)) >> 14; // Q30, |r| <= pi/4 + 2^-30
    let z = mul_q30(r, r);
    // Taylor to r^9 / r^10 on [-pi/4, pi/4]: error below 3e-9, far under Q16's 1.5e-5.
    let f = &INV_FACT_Q30;
    let s = f[1]
        - mul_q30(
            z,
            f[3] - mul_q30(z, f[5] - mul_q30(z, f[7] - mul_q30(z, f[9]))),
        );
    let s = mul_q30(r, s);
    let c = f[0]
        - mul_q30(
            z,
            f[2] - mul_q30(
                z,
                f[4] - mul_q30(z, f[6] - mul_q30(z, f[8] - mul_q30(z, f[10]))),
            ),
        );
    let s = ((s + (1 << 13)) >> 14) as i32;
    let c = ((c + (1 << 13)) >> 14) as i32;
    quadrant(k, s, c)
}

/// `exp(x)` of `x = raw * 2^-frac` (frac <= 32), in Q.frac, saturated to `max_raw`.
fn exp_raw(raw: i64, frac: u32, max_raw: i128) -> i128 {
    let x = (raw as i128) << (62 - frac);
    // x = k ln2 + r, r in [0, ln 2).
    let k = x.div_euclid(LN2_Q62);
    if k > 64 {
        return max_raw;
    }
    if k < -100 {
        return 0;
    }
    let r = x - k * LN2_Q62;
    // e^r = sum r^n / n!, Horner to n = 17 (r < 0.7: error < 1e-18).
    let mut p: i128 = INV_FACT_Q62[17];
    let mut n = 17usize;
    while n > 0 {
        n -= 1;
        p = INV_FACT_Q62[n] + mul_q62(r, p);
    }
    // p in [1, 2) in Q62; result = p * 2^k in Q.frac = p >> (62 - frac - k).
    let shift = 62 - frac as i128 - k;
    let v = if shift >= 0 {
        if shift > 126 {
            0
        } else {
            shr_round(p, shift as u32)
        }
    } else {
        // k > 62 - frac: 2^k >= 2^(63 - frac) exceeds every format's range here.
        let up = -shift;
        if up > 60 {
            return max_raw;
        }
        p << up
    };
    v.min(max_raw)
}

/// `ln(x)` of `x = raw * 2^-frac > 0`, in Q.frac (rounded).
fn ln_raw(raw: i64, frac: u32) -> i128 {
    debug_assert!(raw > 0);
    let top = 63 - raw.leading_zeros(); // raw in [2^top, 2^(top+1))
    let m = (raw as i128) << (62 - top); // mantissa in [1, 2), Q62
                                         // ln m = 2 atanh(s), s = (m - 1)/(m + 1) in [0, 1/3).
    let s = ((m - Q62) << 62) / (m + Q62);
    let s2 = mul_q62(s, s);
    let mut p: i128 = 0;
    let mut j = 14i128;
    while j > 0 {
        j -= 1;
        p = (Q62 + j) / (2 * j + 1) + mul_q62(s2, p);
    }
    let ln_m = 2 * mul_q62(s, p);
    let e = top as i128 - frac as i128;
    shr_round(e * LN2_Q62 + ln_m, 62 - frac)
}

// ---------------------------------------------------------------------------------------------
// The two types.

/// `impl $trait for $name` as `*self = *self $op rhs`, for each `$trait $method $op`.
macro_rules! op_assign {
    ($name:ident; $($trait:ident $method:ident $op:tt),+) => {
        $(
            impl $trait for $name {
                #[inline(always)]
                fn $method(&mut self, rhs: Self) {
                    *self = *self $op rhs;
                }
            }
        )+
    };
}

macro_rules! fixed_scalar {
    (
        $(#[$doc:meta])*
        $name:ident, $inner:ty, $raw:ty, $wide:ty, $uwide:ty, $frac:expr, $sin_cos:expr
    ) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
        #[repr(transparent)]
        pub struct $name(pub $inner);

        impl $name {
            /// Fractional bits.
            pub const FRAC_BITS: u32 = $frac;
            /// The most negative value (saturation bound; `-MAX` minus one unit).
            pub const MIN: Self = Self(<$inner>::MIN);
            /// One unit in the last place, `2^-FRAC_BITS`.
            pub const DELTA: Self = Self(<$inner>::DELTA);

            /// The value `bits * 2^-FRAC_BITS`.
            #[inline(always)]
            pub const fn from_bits(bits: $raw) -> Self {
                Self(<$inner>::from_bits(bits))
            }

            /// The raw two's-complement bits.
            #[inline(always)]
            pub const fn to_bits(self) -> $raw {
                self.0.to_bits()
            }

            /// The `fixed` crate's value.
            #[inline(always)]
            pub const fn inner(self) -> $inner {
                self.0
            }

            #[inline(always)]
            fn saturate(v: $wide) -> Self {
                Self::from_bits(v.clamp(<$raw>::MIN as $wide, <$raw>::MAX as $wide) as $raw)
            }
        }

        impl core::fmt::Debug for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                write!(f, "{}", self.0)
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                core::fmt::Display::fmt(&self.0, f)
            }
        }

        impl Add for $name {
            type Output = Self;
            #[inline(always)]
            fn add(self, rhs: Self) -> Self {
                Self(self.0.saturating_add(rhs.0))
            }
        }

        impl Sub for $name {
            type Output = Self;
            #[inline(always)]
            fn sub(self, rhs: Self) -> Self {
                Self(self.0.saturating_sub(rhs.0))
            }
        }

        impl Mul for $name {
            type Output = Self;
            /// Rounded to nearest (ties towards plus infinity), saturating.
            #[inline(always)]
            fn mul(self, rhs: Self) -> Self {
                let p = self.to_bits() as $wide * rhs.to_bits() as $wide;
                Self::saturate((p + (1 << ($frac - 1))) >> $frac)
            }
        }

        impl Div for $name {
            type Output = Self;
            /// Rounded to nearest, saturating; `x / 0` is `MAX` or `MIN` by the sign of `x`,
            /// `0 / 0` is 0.
            #[inline]
            fn div(self, rhs: Self) -> Self {
                let (a, b) = (self.to_bits() as $wide, rhs.to_bits() as $wide);
                if b == 0 {
                    return match a.cmp(&0) {
                        Ordering::Greater => Self::MAX,
                        Ordering::Less => Self::MIN,
                        Ordering::Equal => Self::ZERO,
                    };
                }
                let num = a << $frac;
                let half = b.abs() / 2;
                // Integer division truncates towards zero: adding half the divisor's magnitude
                // away from zero first rounds to nearest, ties away from zero.
                let q = (num + if num < 0 { -half } else { half }) / b;
                Self::saturate(q)
            }
        }

        impl Neg for $name {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                Self(self.0.saturating_neg())
            }
        }

        op_assign!($name; AddAssign add_assign +, SubAssign sub_assign -,
            MulAssign mul_assign *, DivAssign div_assign /);

        impl From<$inner> for $name {
            fn from(v: $inner) -> Self {
                Self(v)
            }
        }

        impl From<$name> for $inner {
            fn from(v: $name) -> Self {
                v.0
            }
        }

        impl Scalar for $name {
            const ZERO: Self = Self::from_bits(0);
            const ONE: Self = Self::from_bits(1 << $frac);
            const MAX: Self = Self(<$inner>::MAX);

            /// Rounded to nearest and saturated; NaN is 0 (configuration only, never on the
            /// solver's path).
            #[inline]
            fn from_f64(value: f64) -> Self {
                if value.is_nan() {
                    Self::ZERO
                } else {
                    Self(<$inner>::saturating_from_num(value))
                }
            }

            #[inline]
            fn to_f64(self) -> f64 {
                self.0.to_num::<f64>()
            }

            /// Integer shift, rounded to nearest (ties up) and saturated.
            #[inline(always)]
            fn from_fixed(raw: i32, frac_bits: u32) -> Self {
                let raw = raw as $wide;
                if frac_bits >= $frac {
                    let d = frac_bits - $frac;
                    if d == 0 {
                        Self::saturate(raw)
                    } else if d >= 40 {
                        Self::ZERO
                    } else {
                        Self::saturate((raw + (1 << (d - 1))) >> d)
                    }
                } else {
                    let d = $frac - frac_bits;
                    // |raw| < 2^31 and d <= FRAC_BITS: the shift fits the wide type.
                    Self::saturate(raw << d)
                }
            }

            #[inline]
            fn from_u32(value: u32) -> Self {
                Self::saturate((value as $wide) << $frac)
            }

            /// Always `true`: a fixed-point value is a number (overflow saturates).
            #[inline(always)]
            fn is_finite(self) -> bool {
                true
            }

            /// Rounded integer square root; 0 for negative input.
            #[inline]
            fn sqrt(self) -> Self {
                let raw = self.to_bits();
                if raw <= 0 {
                    return Self::ZERO;
                }
                let v = (raw as $uwide) << $frac;
                let r = v.isqrt();
                // Round to nearest: (r + 1/2)^2 = r^2 + r + 1/4.
                let r = if v - r * r > r { r + 1 } else { r };
                Self::saturate(r as $wide)
            }

            #[inline]
            fn sin(self) -> Self {
                self.sin_cos().0
            }

            #[inline]
            fn cos(self) -> Self {
                self.sin_cos().1
            }

            #[inline]
            fn sin_cos(self) -> (Self, Self) {
                let (s, c) = $sin_cos(self.to_bits());
                (Self::from_bits(s), Self::from_bits(c))
            }

            /// Saturates at `MAX`; 0 where the result is below half a unit.
            #[inline]
            fn exp(self) -> Self {
                let v = exp_raw(self.to_bits() as i64, $frac, <$raw>::MAX as i128);
                Self::from_bits(v as $raw)
            }

            /// `-MAX` for input `<= 0` (where floats give minus infinity or NaN).
            #[inline]
            fn ln(self) -> Self {
                let raw = self.to_bits();
                if raw <= 0 {
                    return -Self::MAX;
                }
                let v = ln_raw(raw as i64, $frac);
                Self::from_bits(v.clamp(-(<$raw>::MAX as i128), <$raw>::MAX as i128) as $raw)
            }
        }
    };
}

fixed_scalar!(
    /// Q16.16 fixed point ([`I16F16`]): range +-32768, resolution 2^-16 = 1.5e-5. For the unicycle
    /// and the Dubins car (see the module docs for the cost budget).
    Fix32,
    I16F16,
    i32,
    i64,
    u64,
    16,
    sin_cos_q16
);

fixed_scalar!(
    /// Q32.32 fixed point ([`I32F32`]): range +-2.1e9, resolution 2^-32 = 2.3e-10. For the
    /// quadcopter, whose costs (paper weights, Q = 1000) reach ~1e6 (see the module docs).
    Fix64,
    I32F32,
    i64,
    i128,
    u128,
    32,
    sin_cos_q32
);

#[cfg(test)]
mod tests {
    use super::*;

    fn close<S: Scalar>(got: S, want: f64, tol: f64, what: &str) {
        let g = got.to_f64();
        assert!((g - want).abs() <= tol, "{what}: {g} vs {want}");
    }

    #[test]
    fn constants_are_exact() {
        close(
            Fix64::from_bits((LN2_Q62 >> 30) as i64),
            core::f64::consts::LN_2,
            1e-9,
            "ln2",
        );
        close(
            Fix64::from_bits((PIO2_Q62 >> 30) as i64),
            core::f64::consts::FRAC_PI_2,
            1e-9,
            "pi/2",
        );
        close(
            Fix64::from_bits((TWO_OVER_PI_Q62 >> 30) as i64),
            core::f64::consts::FRAC_2_PI,
            1e-9,
            "2/pi",
        );
        assert!(
            (PIO2_Q44 as f64 / (1u64 << 44) as f64 - core::f64::consts::FRAC_PI_2).abs() < 1e-13
        );
        assert!(
            (TWO_OVER_PI_Q30 as f64 / (1u64 << 30) as f64 - core::f64::consts::FRAC_2_PI).abs()
                < 1e-9
        );
    }

    fn check_elementary<S: Scalar>(ulp: f64, slack: f64) {
        // A sparser sweep under Miri (it interprets every evaluation).
        let stride = if cfg!(miri) { 41.0 } else { 1.0 };
        let tol = slack * ulp;
        let mut x = -200.0;
        while x < 200.0 {
            let v = S::from_f64(x);
            let xv = v.to_f64();
            let (s, c) = v.sin_cos();
            close(s, xv.sin(), tol, "sin");
            close(c, xv.cos(), tol, "cos");
            x += 0.0173 * stride;
        }
        let mut x = -30.0;
        while x < 10.0 {
            let v = S::from_f64(x);
            let want = v.to_f64().exp();
            close(v.exp(), want, tol + want * 4e-9, "exp");
            x += 0.0071 * stride;
        }
        let mut x = 1e-4;
        while x < 20000.0 {
            let v = S::from_f64(x);
            close(v.ln(), v.to_f64().ln(), tol, "ln");
            close(v.sqrt(), v.to_f64().sqrt(), tol, "sqrt");
            x *= if cfg!(miri) { 1.6 } else { 1.013 };
        }
    }

    #[test]
    fn elementary_functions_are_within_two_units() {
        check_elementary::<Fix32>(1.0 / 65536.0, 1.0);
        check_elementary::<Fix64>(1.0 / 4294967296.0, 2.0);
    }

    #[test]
    fn arithmetic_saturates_and_never_panics() {
        for max in [Fix32::MAX.to_f64(), Fix64::MAX.to_f64()] {
            assert!(max > 30000.0);
        }
        assert_eq!(Fix32::MAX + Fix32::ONE, Fix32::MAX);
        assert_eq!(Fix32::MIN - Fix32::ONE, Fix32::MIN);
        assert_eq!(Fix32::MAX * Fix32::from_f64(2.0), Fix32::MAX);
        assert_eq!(Fix32::MAX * Fix32::from_f64(-2.0), Fix32::MIN);
        assert_eq!(-Fix32::MIN, Fix32::MAX);
        assert_eq!(Fix32::ONE / Fix32::ZERO, Fix32::MAX);
        assert_eq!(-Fix32::ONE / Fix32::ZERO, Fix32::MIN);
        assert_eq!(Fix32::ZERO / Fix32::ZERO, Fix32::ZERO);
        assert_eq!(Fix32::MAX / Fix32::DELTA, Fix32::MAX);
        assert_eq!(Fix64::MIN / Fix64::from_f64(-0.5), Fix64::MAX);
        assert_eq!(Fix32::from_f64(1e10), Fix32::MAX);
        assert_eq!(Fix32::from_f64(f64::NAN), Fix32::ZERO);
        assert_eq!(Fix32::from_f64(f64::NEG_INFINITY), Fix32::MIN);
        assert_eq!(Fix32::from_u32(u32::MAX), Fix32::MAX);
        assert_eq!(Fix64::from_u32(1024).to_f64(), 1024.0);
        assert_eq!(Fix32::MAX.exp(), Fix32::MAX);
        assert_eq!(Fix32::MIN.exp(), Fix32::ZERO);
        assert_eq!(Fix64::from_f64(30.0).exp(), Fix64::MAX);
        assert_eq!(Fix32::ZERO.ln(), -Fix32::MAX);
        assert_eq!(Fix32::from_f64(-1.0).sqrt(), Fix32::ZERO);
        assert_eq!(Fix32::MAX * Fix32::from_f64(0.5), Fix32::from_bits(1 << 30));
        // Extremes through the elementary functions.
        for v in [Fix32::MIN, Fix32::MAX, Fix32::DELTA, -Fix32::DELTA] {
            let _ = (v.sin_cos(), v.exp(), v.ln(), v.sqrt(), v / v, v * v);
        }
        for v in [Fix64::MIN, Fix64::MAX, Fix64::DELTA, -Fix64::DELTA] {
            let _ = (v.sin_cos(), v.exp(), v.ln(), v.sqrt(), v / v, v * v);
        }
        assert!(Fix64::MAX.sin().abs() <= Fix64::ONE);
    }

    #[test]
    fn rounding_is_to_nearest() {
        let third = Fix32::ONE / Fix32::from_f64(3.0);
        assert_eq!(third.to_bits(), 21845); // 65536 / 3 = 21845.33
        let two_thirds = Fix32::from_f64(2.0) / Fix32::from_f64(3.0);
        assert_eq!(two_thirds.to_bits(), 43691); // 43690.67
        assert_eq!(
            (-Fix32::from_f64(2.0) / Fix32::from_f64(3.0)).to_bits(),
            -43691
        );
        // dt * v rounds to nearest, not down.
        let dt = Fix32::from_f64(0.02);
        assert_eq!(dt.to_bits(), 1311);
        assert_eq!((dt * Fix32::from_f64(0.5)).to_bits(), 656);
    }

    #[test]
    fn noise_conversion_is_exact_or_rounded() {
        // Q8.24 -> Q16.16 rounds, -> Q32.32 is exact.
        assert_eq!(Fix32::from_fixed(3 << 24, 24), Fix32::from_f64(3.0));
        assert_eq!(Fix32::from_fixed(0x80, 24).to_bits(), 1);
        assert_eq!(Fix32::from_fixed(0x7F, 24).to_bits(), 0);
        assert_eq!(Fix64::from_fixed(-(1 << 23), 24).to_f64(), -0.5);
        assert_eq!(Fix64::from_fixed(12345, 24).to_bits(), 12345 << 8);
        assert_eq!(Fix32::from_fixed(i32::MAX, 0), Fix32::MAX);
        assert_eq!(Fix32::from_fixed(-5, 63), Fix32::ZERO);
    }
}
