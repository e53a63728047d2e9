//! `Fix64` (Q32.32) and `Fix32` (Q16.16) arithmetic (`dss-core/src/fixed.rs`) against
//! references in `i128` of the documented rules.
//!
//! The input is read as pairs of raw values (8 bytes for `Fix64`, then 4 for `Fix32`, little
//! endian); for each pair, checked against the exact value computed in `i128`:
//!
//! - `+`, `-`, negation: the exact result, saturated to `[MIN, MAX]`;
//! - `*`: rounded to nearest, ties towards plus infinity, then saturated: unsaturated, the
//!   remainder `a b - q 2^F` lies in `[-2^(F-1), 2^(F-1))`;
//! - `/`: rounded to nearest, ties away from zero, saturated; `x / 0` is `MAX` or `MIN` by the
//!   sign of `x`, `0 / 0` is 0;
//! - `sqrt`: the integer square root of `a 2^F` rounded to nearest (0 for `a <= 0`);
//! - `from_u32`, `from_fixed`: exact shifts, rounded to nearest (ties up) and saturated;
//! - `sin` and `cos` stay within `[-1, 1]` (two units of slack) and their squares sum to 1
//!   within 2^-12; `exp` is never negative and `ln` of a non-positive number is `-MAX`.
//!
//! Seeds: `corpus/fix_arith/seed-*` (the edges: 0, ±1 unit, ±1, MIN, MAX, halves).

#![no_main]

use dss_core::{Fix32, Fix64, Scalar};
use libfuzzer_sys::fuzz_target;

/// Round `n / d` (`d` a positive even number) to nearest, ties towards plus infinity.
fn round_half_up(n: i128, d: i128) -> i128 {
    (n + d / 2).div_euclid(d)
}

/// Round `n / d` (d != 0, |n| < 2^100) to nearest, ties away from zero.
fn round_half_away(n: i128, d: i128) -> i128 {
    let (n, d) = if d < 0 { (-n, -d) } else { (n, d) };
    let q = (2 * n.abs() + d).div_euclid(2 * d);
    if n < 0 {
        -q
    } else {
        q
    }
}

/// Largest `r` with `r * r <= v`.
fn isqrt(v: i128) -> i128 {
    let mut r = (v as f64).sqrt() as i128;
    while r * r > v {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= v {
        r += 1;
    }
    r
}

macro_rules! check {
    ($t:ty, $raw:ty, $frac:expr, $a:expr, $b:expr, $k:expr) => {{
        let (a, b): ($raw, $raw) = ($a, $b);
        let (x, y) = (<$t>::from_bits(a), <$t>::from_bits(b));
        let (lo, hi) = (<$raw>::MIN as i128, <$raw>::MAX as i128);
        let sat = |v: i128| v.clamp(lo, hi);
        let bits = |v: $t| v.to_bits() as i128;
        let (a, b) = (a as i128, b as i128);
        let one = 1i128 << $frac;
        assert_eq!(bits(x + y), sat(a + b), "{a} + {b}");
        assert_eq!(bits(x - y), sat(a - b), "{a} - {b}");
        assert_eq!(bits(-x), sat(-a), "-{a}");
        assert_eq!(bits(x * y), sat(round_half_up(a * b, one)), "{a} * {b}");
        let q = match (b, a.signum()) {
            (0, 1) => hi,
            (0, -1) => lo,
            (0, _) => 0,
            _ => sat(round_half_away(a * one, b)),
        };
        assert_eq!(bits(x / y), q, "{a} / {b}");
        let root = if a <= 0 {
            0
        } else {
            // round(sqrt(v)) = floor(sqrt(v) + 1/2) = floor(sqrt(4v) + 1) / 2.
            (isqrt(4 * (a * one)) + 1) / 2
        };
        assert_eq!(bits(x.sqrt()), sat(root), "sqrt {a}");
        assert_eq!(
            bits(<$t>::from_u32($k as u32)),
            sat(($k as u32 as i128) * one),
            "from_u32 {}",
            $k as u32
        );
        let frac_bits = ($k >> 32) as u32 % 64;
        let raw32 = $k as u32 as i32;
        let shift = frac_bits as i32 - $frac as i32;
        let want = if shift <= 0 {
            sat((raw32 as i128) << (-shift))
        } else if shift >= 40 {
            0
        } else {
            sat(round_half_up(raw32 as i128, 1i128 << shift))
        };
        assert_eq!(
            bits(<$t>::from_fixed(raw32, frac_bits)),
            want,
            "from_fixed {raw32} {frac_bits}"
        );
        let (s, c) = x.sin_cos();
        let slack = 2;
        assert!(
            bits(s).abs() <= one + slack && bits(c).abs() <= one + slack,
            "sin_cos {a}"
        );
        let norm = (bits(s) * bits(s) + bits(c) * bits(c)) >> $frac;
        assert!(
            (norm - one).abs() <= one >> 12,
            "sin^2 + cos^2 at {a}: {norm}"
        );
        assert!(bits(x.exp()) >= 0, "exp {a}");
        if a <= 0 {
            assert_eq!(bits(x.ln()), -hi, "ln {a}");
        }
    }};
}

fuzz_target!(|data: &[u8]| {
    for chunk in data.chunks_exact(24) {
        let a = i64::from_le_bytes(chunk[0..8].try_into().unwrap());
        let b = i64::from_le_bytes(chunk[8..16].try_into().unwrap());
        let k = u64::from_le_bytes(chunk[16..24].try_into().unwrap());
        check!(Fix64, i64, 32, a, b, k);
        check!(Fix32, i32, 16, a as i32, b as i32, k);
        check!(Fix32, i32, 16, (a >> 32) as i32, (b >> 32) as i32, k);
    }
});
