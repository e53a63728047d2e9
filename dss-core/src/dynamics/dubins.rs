//! Dubins car with speed state: state `[px, py, theta, v]`, control `[omega, a]`.

use super::{heading_derivative_lanes, Dynamics};
use crate::cost::ControlBounds;
use crate::scalar::Scalar;

/// `F = [v cos(theta), v sin(theta), omega, a]` (paper eq. for the Dubins car).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dubins;

impl<S: Scalar> Dynamics<S, 4, 2> for Dubins {
    const POSITION: [Option<usize>; 3] = [Some(0), Some(1), None];

    fn stopped(&self, x: &[S; 4]) -> [S; 4] {
        [x[0], x[1], x[2], S::ZERO]
    }

    #[inline(always)]
    fn derivative_lanes<const L: usize>(&self, x: &[[S; L]; 4], u: &[[S; L]; 2]) -> [[S; L]; 4] {
        heading_derivative_lanes(&x[2], &x[3], [&u[0], &u[1]])
    }

    /// The speed is the state `v`, changed by the control `a`: Euler steps move the position
    /// by `dt sum v_i` with `|v_i| <= |v_0| + i a_max dt`, at most `|v_0| t + a_max t^2 / 2`.
    fn reach(&self, x: &[S; 4], bounds: &ControlBounds<S, 2>, t: S) -> Option<S> {
        let a = bounds.lower[1].abs().max(bounds.upper[1].abs());
        Some(x[3].abs() * t + S::from_f64(0.5) * a * t * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_acceleration_along_a_line() {
        // theta = 0, a constant: v_k = v0 + k a dt and, for explicit Euler,
        // p_k = p0 + dt * sum_{i<k} v_i = p0 + k dt v0 + a dt^2 k (k - 1) / 2.
        let (a, dt, v0) = (0.5f64, 0.02, 1.0);
        let mut x = [0.0f64, 0.0, 0.0, v0];
        let k = 200;
        for _ in 0..k {
            x = Dubins.step(&x, &[0.0, a], dt);
        }
        let kf = k as f64;
        assert!((x[3] - (v0 + kf * a * dt)).abs() < 1e-12);
        let p = kf * dt * v0 + a * dt * dt * kf * (kf - 1.0) / 2.0;
        assert!((x[0] - p).abs() < 1e-10, "{} vs {p}", x[0]);
        assert_eq!(x[1], 0.0);
    }

    #[test]
    // Miri: tens of thousands of Euler steps (minutes in the interpreter); safe arithmetic only.
    #[cfg_attr(miri, ignore)]
    fn constant_rate_turn_follows_the_circle() {
        let (v, w, dt) = (2.0f64, 0.5, 1e-4);
        let mut x = [0.0f64, 0.0, 0.0, v];
        let steps = (core::f64::consts::PI / (w * dt)) as usize; // half a turn
        for _ in 0..steps {
            x = Dubins.step(&x, &[w, 0.0], dt);
        }
        let radius = v / w;
        let r = (x[0] * x[0] + (x[1] - radius) * (x[1] - radius)).sqrt();
        assert!((r - radius).abs() < 2e-3, "radius {r}");
        assert!((x[1] - 2.0 * radius).abs() < 2e-3, "{x:?}");
        assert_eq!(x[3], v);
    }
}
