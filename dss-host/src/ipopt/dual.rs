//! Forward-mode automatic differentiation: a dual number with `N` directional derivatives, as a
//! dss-core [`Scalar`], so that the core's own model step (`Dynamics::step`) gives the exact
//! Jacobians of one Euler step.

use core::cmp::Ordering;
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};
use dss_core::Scalar;

/// `re + eps . e`: a value and its derivatives along `N` directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// The value.
    pub re: f64,
    /// Its derivative along each direction.
    pub eps: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// A constant (no derivative).
    pub const fn constant(re: f64) -> Self {
        Dual { re, eps: [0.0; N] }
    }

    /// The variable of direction `k`: derivative 1 along it, 0 along the others.
    pub fn variable(re: f64, k: usize) -> Self {
        let mut eps = [0.0; N];
        eps[k] = 1.0;
        Dual { re, eps }
    }

    /// `f(re)` with the chain rule: `f'(re) eps`.
    fn chain(self, value: f64, slope: f64) -> Self {
        Dual {
            re: value,
            eps: self.eps.map(|e| slope * e),
        }
    }
}

impl<const N: usize> Default for Dual<N> {
    fn default() -> Self {
        Self::constant(0.0)
    }
}

/// Ordered by value: the branches a model takes (`min`, `max`, `abs`) are those of its value.
impl<const N: usize> PartialOrd for Dual<N> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        self.re.partial_cmp(&other.re)
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Dual {
            re: self.re + o.re,
            eps: core::array::from_fn(|k| self.eps[k] + o.eps[k]),
        }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Dual {
            re: self.re - o.re,
            eps: core::array::from_fn(|k| self.eps[k] - o.eps[k]),
        }
    }
}

/// The product rule: `(a b)' = a' b + a b'`.
#[allow(clippy::suspicious_arithmetic_impl)]
impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Dual {
            re: self.re * o.re,
            eps: core::array::from_fn(|k| self.eps[k] * o.re + self.re * o.eps[k]),
        }
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let re = self.re * inv;
        Dual {
            re,
            eps: core::array::from_fn(|k| (self.eps[k] - re * o.eps[k]) * inv),
        }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    fn neg(self) -> Self {
        Dual {
            re: -self.re,
            eps: self.eps.map(|e| -e),
        }
    }
}

impl<const N: usize> AddAssign for Dual<N> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const N: usize> SubAssign for Dual<N> {
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<const N: usize> MulAssign for Dual<N> {
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl<const N: usize> Scalar for Dual<N> {
    const ZERO: Self = Self::constant(0.0);
    const ONE: Self = Self::constant(1.0);
    const MAX: Self = Self::constant(f64::MAX);

    fn from_f64(value: f64) -> Self {
        Self::constant(value)
    }
    fn to_f64(self) -> f64 {
        self.re
    }
    fn from_fixed(raw: i32, frac_bits: u32) -> Self {
        Self::constant(f64::from_fixed(raw, frac_bits))
    }
    fn from_u32(value: u32) -> Self {
        Self::constant(value as f64)
    }
    fn is_finite(self) -> bool {
        self.re.is_finite() && self.eps.iter().all(|e| e.is_finite())
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c)
    }
    fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s)
    }
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.re.ln(), 1.0 / self.re)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central difference of `f` at `x`.
    fn central(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6;
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    /// An operation on duals and the same on reals.
    type Pair = (fn(Dual<1>) -> Dual<1>, fn(f64) -> f64);

    #[test]
    fn every_operation_matches_finite_differences() {
        let x = 0.7;
        let d = Dual::<1>::variable(x, 0);
        let ops: [Pair; 7] = [
            (
                |v| v * v * v - v / (v + Dual::ONE),
                |v| v * v * v - v / (v + 1.0),
            ),
            (Scalar::sqrt, f64::sqrt),
            (Scalar::sin, f64::sin),
            (Scalar::cos, f64::cos),
            (Scalar::exp, f64::exp),
            (Scalar::ln, f64::ln),
            (|v| -(v - Dual::from_f64(2.0)) * v, |v| -(v - 2.0) * v),
        ];
        for (i, (dual, real)) in ops.iter().enumerate() {
            let y = dual(d);
            assert!((y.re - real(x)).abs() < 1e-15, "op {i}");
            let fd = central(real, x);
            assert!((y.eps[0] - fd).abs() < 1e-8, "op {i}: {} vs {fd}", y.eps[0]);
        }
    }

    #[test]
    fn compound_assignments_carry_the_derivatives() {
        let mut a = Dual::<2>::variable(2.0, 0);
        let b = Dual::<2>::variable(3.0, 1);
        a *= b; // 6, d = (3, 2)
        a += b; // 9, d = (3, 3)
        a -= Dual::constant(1.0);
        assert_eq!(
            a,
            Dual {
                re: 8.0,
                eps: [3.0, 3.0]
            }
        );
        assert!(Dual::<2>::constant(1.0) < Dual::variable(2.0, 0));
    }
}
