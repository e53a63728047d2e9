//! Continuous-time dynamics `dx/dt = F(x, u)`, integrated with explicit Euler at a fixed `dt`.
//!
//! A model is written once, for `L` robots side by side (structure of arrays: `x[k][l]` is state
//! `k` of robot `l`), which lets the compiler vectorise the rollouts of the stochastic search
//! across samples; the one-robot methods are the same code with `L = 1`, so both paths give the
//! same bits.

mod dubins;
mod quadcopter;
mod system;
mod unicycle;

pub use dubins::Dubins;
pub use quadcopter::Quadcopter;
pub use system::System;
pub use unicycle::Unicycle;

use crate::cost::ControlBounds;
use crate::scalar::Scalar;

/// A robot model with `NX` states and `NU` controls.
pub trait Dynamics<S: Scalar, const NX: usize, const NU: usize> {
    /// `F(x, u)` for `L` robots side by side.
    fn derivative_lanes<const L: usize>(&self, x: &[[S; L]; NX], u: &[[S; L]; NU]) -> [[S; L]; NX];

    /// Indices of the state components that hold the position `[x, y, z]` in metres (`None`
    /// for `z` in planar models, which then sit at `z = 0`); collision checks use them.
    const POSITION: [Option<usize>; 3];

    /// The control that holds the robot at rest (hover thrust for a quadcopter, zero for
    /// ground robots); plans start from it.
    fn rest_control(&self) -> [S; NU] {
        [S::ZERO; NU]
    }

    /// The state of the robot brought to a standstill where it is (velocities zeroed, pose
    /// kept): a robot whose controller crashed or is rebooting, brakes on. Kinematic models,
    /// which have no velocity state, keep `x` as it is.
    fn stopped(&self, x: &[S; NX]) -> [S; NX] {
        *x
    }

    /// The farthest the position can move, in metres, in `t` seconds of Euler steps from the
    /// state `x` under controls within `bounds`; `None` when the controls alone do not bound
    /// it (the default: the quadcopter's thrust is not checked against a speed). A neighbour's
    /// state that moves it farther than this since it was last heard is not believed
    /// ([`InboxError::Implausible`](crate::InboxError::Implausible)).
    fn reach(&self, x: &[S; NX], bounds: &ControlBounds<S, NU>, t: S) -> Option<S> {
        let _ = (x, bounds, t);
        None
    }

    /// `F(x, u)` for one robot.
    #[inline]
    fn derivative(&self, x: &[S; NX], u: &[S; NU]) -> [S; NX] {
        self.derivative_lanes(&x.map(|v| [v]), &u.map(|v| [v]))
            .map(|[v]| v)
    }

    /// One explicit Euler step for `L` robots: `x += dt * F(x, u)`.
    #[inline(always)]
    fn step_lanes<const L: usize>(&self, x: &mut [[S; L]; NX], u: &[[S; L]; NU], dt: S) {
        let dx = self.derivative_lanes(x, u);
        for k in 0..NX {
            for l in 0..L {
                x[k][l] += dt * dx[k][l];
            }
        }
    }

    /// One explicit Euler step for one robot: `x + dt * F(x, u)`.
    #[inline]
    fn step(&self, x: &[S; NX], u: &[S; NU], dt: S) -> [S; NX] {
        let mut lanes = x.map(|v| [v]);
        self.step_lanes(&mut lanes, &u.map(|v| [v]), dt);
        lanes.map(|[v]| v)
    }

    /// Position of one robot, `[x, y, z]` in metres.
    #[inline]
    fn position(&self, x: &[S; NX]) -> [S; 3] {
        Self::POSITION.map(|i| i.and_then(|i| x.get(i).copied()).unwrap_or(S::ZERO))
    }

    /// Positions of `L` robots side by side.
    #[inline(always)]
    fn position_lanes<const L: usize>(&self, x: &[[S; L]; NX]) -> [[S; L]; 3] {
        Self::POSITION.map(|i| i.and_then(|i| x.get(i).copied()).unwrap_or([S::ZERO; L]))
    }
}

/// `F` of a planar vehicle for `L` lanes: rows 0 and 1 the velocity `v cos(theta)`,
/// `v sin(theta)` of the heading `theta` (state 2) at the speed `v`, then `rest` (the
/// [`Unicycle`]'s and the [`Dubins`] car's `F`).
#[inline(always)]
fn heading_derivative_lanes<S: Scalar, const L: usize, const N: usize, const R: usize>(
    theta: &[S; L],
    v: &[S; L],
    rest: [&[S; L]; R],
) -> [[S; L]; N] {
    let (sin, cos) = S::sin_cos_lanes(theta);
    let mut d = [[S::ZERO; L]; N];
    for l in 0..L {
        d[0][l] = v[l] * cos[l];
        d[1][l] = v[l] * sin[l];
        for (k, r) in rest.iter().enumerate() {
            d[2 + k][l] = r[l];
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::NoiseKey;

    /// The lane path and the one-robot path are the same code; check it stays bit for bit so,
    /// including angles far outside [-pi, pi] where the sine falls back to libm.
    fn lanes_match_scalar<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(model: &D) {
        let mut noise = NoiseKey::new(5).stream(1);
        let mut x = [[0.0f32; 8]; NX];
        let mut u = [[0.0f32; 8]; NU];
        for (k, row) in x.iter_mut().enumerate() {
            for (l, v) in row.iter_mut().enumerate() {
                let scale = if l == 7 { 1e5 } else { 3.0 };
                *v = scale * noise.next_normal::<f32>() + k as f32;
            }
        }
        for row in u.iter_mut() {
            for v in row.iter_mut() {
                *v = 2.0 * noise.next_normal::<f32>() + 5.0;
            }
        }
        let mut stepped = x;
        model.step_lanes(&mut stepped, &u, 0.02);
        for l in 0..8 {
            let xs: [f32; NX] = core::array::from_fn(|k| x[k][l]);
            let us: [f32; NU] = core::array::from_fn(|k| u[k][l]);
            let next = model.step(&xs, &us, 0.02);
            for k in 0..NX {
                assert_eq!(
                    next[k].to_bits(),
                    stepped[k][l].to_bits(),
                    "state {k}, lane {l}"
                );
            }
        }
    }

    #[test]
    fn lane_and_scalar_steps_agree_bit_for_bit() {
        lanes_match_scalar(&Unicycle);
        lanes_match_scalar(&Dubins);
        lanes_match_scalar(&Quadcopter::default());
    }
}
