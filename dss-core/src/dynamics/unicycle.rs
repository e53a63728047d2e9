//! Unicycle: state `[px, py, theta]`, control `[v, omega]`.

use super::{heading_derivative_lanes, Dynamics};
use crate::cost::ControlBounds;
use crate::scalar::Scalar;

/// Kinematic unicycle, `F = [v cos(theta), v sin(theta), omega]` (paper eq. for the unicycle).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Unicycle;

impl<S: Scalar> Dynamics<S, 3, 2> for Unicycle {
    const POSITION: [Option<usize>; 3] = [Some(0), Some(1), None];

    #[inline(always)]
    fn derivative_lanes<const L: usize>(&self, x: &[[S; L]; 3], u: &[[S; L]; 2]) -> [[S; L]; 3] {
        heading_derivative_lanes(&x[2], &u[0], [&u[1]])
    }

    /// The speed is the control `v`: at most `max(|lower_v|, |upper_v|) t`.
    fn reach(&self, _x: &[S; 3], bounds: &ControlBounds<S, 2>, t: S) -> Option<S> {
        Some(bounds.lower[0].abs().max(bounds.upper[0].abs()) * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_is_exact() {
        // theta = 0 and omega = 0: Euler integrates a straight line exactly.
        let mut x = [1.0f64, -2.0, 0.0];
        for _ in 0..100 {
            x = Unicycle.step(&x, &[0.5, 0.0], 0.02);
        }
        assert!((x[0] - (1.0 + 0.5 * 0.02 * 100.0)).abs() < 1e-12);
        assert_eq!(x[1], -2.0);
        assert_eq!(x[2], 0.0);
    }

    #[test]
    // Miri: tens of thousands of Euler steps (minutes in the interpreter); safe arithmetic only.
    #[cfg_attr(miri, ignore)]
    fn constant_rate_turn_follows_the_circle() {
        // v = 1, omega = 1: a circle of radius 1 about (0, 1). Euler's error is O(dt) per
        // revolution; at dt = 1e-4 a quarter turn stays within 1e-4 of the circle.
        let (v, w, dt) = (1.0f64, 1.0, 1e-4);
        let mut x = [0.0f64, 0.0, 0.0];
        let steps = (core::f64::consts::FRAC_PI_2 / (w * dt)) as usize;
        for k in 0..steps {
            x = Unicycle.step(&x, &[v, w], dt);
            // Heading integrates exactly: theta_k = k w dt.
            assert!((x[2] - (k + 1) as f64 * w * dt).abs() < 1e-12);
        }
        let r = (x[0] * x[0] + (x[1] - 1.0) * (x[1] - 1.0)).sqrt();
        assert!((r - 1.0).abs() < 1e-4, "radius {r}");
        // A quarter turn ends near (1, 1).
        assert!(
            (x[0] - 1.0).abs() < 1e-3 && (x[1] - 1.0).abs() < 1e-3,
            "{x:?}"
        );
    }
}
