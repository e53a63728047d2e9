//! A trajectory over the horizon: the unit that copies, globals and duals are made of.

use crate::cost::ControlBounds;
use crate::dynamics::Dynamics;
use crate::scalar::Scalar;

/// A trajectory over the horizon: states after steps 1..=H and the controls of steps 0..H.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trajectory<S, const NX: usize, const NU: usize, const H: usize> {
    /// `x[t]`: the state after step `t`.
    pub x: [[S; NX]; H],
    /// `u[t]`: the control of step `t`.
    pub u: [[S; NU]; H],
}

impl<S: Scalar, const NX: usize, const NU: usize, const H: usize> Trajectory<S, NX, NU, H> {
    /// All zeros.
    pub const fn zero() -> Self {
        Self {
            x: [[S::ZERO; NX]; H],
            u: [[S::ZERO; NU]; H],
        }
    }

    /// Rolls `controls` (the first `horizon` steps) out from `x0`.
    pub fn rollout<D: Dynamics<S, NX, NU>>(
        dynamics: &D,
        dt: S,
        x0: &[S; NX],
        controls: &[[S; NU]],
    ) -> Self {
        let mut traj = Self::zero();
        let mut x = *x0;
        for (t, u) in controls.iter().take(H).enumerate() {
            x = dynamics.step(&x, u, dt);
            traj.x[t] = x;
            traj.u[t] = *u;
        }
        traj
    }

    /// Drops step 0 and repeats the last step (the warm-start shift between ticks).
    pub fn shift(&mut self, horizon: usize) {
        let horizon = horizon.min(H);
        if horizon > 1 {
            self.x.copy_within(1..horizon, 0);
            self.u.copy_within(1..horizon, 0);
        }
    }

    /// Whether, over the first `horizon` steps, every state lies within `tol` of `x0` and every
    /// control within `tol` of `bounds` (when given), component by component: the plausibility
    /// test of a trajectory heard from another agent ([`AgentConfig::max_deviation`]).
    ///
    /// [`AgentConfig::max_deviation`]: crate::AgentConfig::max_deviation
    pub(super) fn plausible(
        &self,
        horizon: usize,
        x0: &[S; NX],
        bounds: Option<&ControlBounds<S, NU>>,
        tol: S,
    ) -> bool {
        let horizon = horizon.min(H);
        let states = self.x[..horizon]
            .iter()
            .all(|x| x.iter().zip(x0).all(|(v, c)| (*v - *c).abs() <= tol));
        let controls = bounds.is_none_or(|b| {
            self.u[..horizon]
                .iter()
                .all(|u| (0..NU).all(|k| u[k] >= b.lower[k] - tol && u[k] <= b.upper[k] + tol))
        });
        states && controls
    }

    pub(super) fn is_finite(&self, horizon: usize) -> bool {
        self.x[..horizon.min(H)]
            .iter()
            .flatten()
            .all(|v| v.is_finite())
            && self.u[..horizon.min(H)]
                .iter()
                .flatten()
                .all(|v| v.is_finite())
    }
}

/// Sets every state and control of `traj` to zero, in place.
pub(super) fn zero_trajectory<S: Scalar, const NX: usize, const NU: usize, const H: usize>(
    traj: &mut Trajectory<S, NX, NU, H>,
) {
    traj.x.fill([S::ZERO; NX]);
    traj.u.fill([S::ZERO; NU]);
}
