//! The robot models as the IPOPT baseline plans with them: dss-core's own Euler step, in `f64`,
//! and its exact Jacobians by forward-mode differentiation of that same step ([`Dual`]).

use super::dual::Dual;
use dss_core::{ControlBounds, Dubins, Dynamics, Quadcopter, Unicycle};

/// Directions of the dual numbers: every state and control of the largest model (the
/// quadcopter's 12 + 4).
pub const DIRECTIONS: usize = 16;

/// One Euler step and its Jacobians: `next = x + dt F(x, u)`, `a = d next / d x`,
/// `b = d next / d u` (row `i` is state `i` of `next`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear<const NX: usize, const NU: usize> {
    /// The state after the step.
    pub next: [f64; NX],
    /// Its derivative by the state before.
    pub a: [[f64; NX]; NX],
    /// Its derivative by the control.
    pub b: [[f64; NU]; NX],
}

/// A robot model the baseline can plan with.
pub trait Model<const NX: usize, const NU: usize>: Sync {
    /// The state components holding `[x, y, z]` (dss-core's `Dynamics::POSITION`).
    const POSITION: [Option<usize>; 3];
    /// One Euler step (dss-core's `Dynamics::step` in `f64`).
    fn step(&self, x: &[f64; NX], u: &[f64; NU], dt: f64) -> [f64; NX];
    /// The step with its Jacobians.
    fn linearise(&self, x: &[f64; NX], u: &[f64; NU], dt: f64) -> Linear<NX, NU>;
    /// The control that holds the robot at rest: the first plan.
    fn rest_control(&self) -> [f64; NU];
    /// The farthest the position can move in `t` seconds from `x` under controls within
    /// `bounds` (dss-core's `Dynamics::reach`), `None` when the controls do not bound it.
    fn reach(&self, x: &[f64; NX], bounds: &ControlBounds<f64, NU>, t: f64) -> Option<f64>;

    /// The position `[x, y, z]` of `x` (`z = 0` for planar models).
    fn position(x: &[f64; NX]) -> [f64; 3] {
        Self::POSITION.map(|i| i.map_or(0.0, |i| x[i]))
    }
}

/// [`Model::linearise`] of the dynamics `m` written for dual numbers: the state and the control
/// seeded as the first `NX + NU` directions, one evaluation of the core's step.
fn linearise_with<M, const NX: usize, const NU: usize>(
    m: &M,
    x: &[f64; NX],
    u: &[f64; NU],
    dt: f64,
) -> Linear<NX, NU>
where
    M: Dynamics<Dual<DIRECTIONS>, NX, NU>,
{
    const { assert!(NX + NU <= DIRECTIONS) };
    let xd: [Dual<DIRECTIONS>; NX] = core::array::from_fn(|k| Dual::variable(x[k], k));
    let ud: [Dual<DIRECTIONS>; NU] = core::array::from_fn(|j| Dual::variable(u[j], NX + j));
    let y = m.step(&xd, &ud, Dual::constant(dt));
    Linear {
        next: y.map(|v| v.re),
        a: y.map(|v| core::array::from_fn(|k| v.eps[k])),
        b: y.map(|v| core::array::from_fn(|j| v.eps[NX + j])),
    }
}

/// [`Model`] for a model type that is its own dynamics for every scalar (no parameters).
macro_rules! unit_model {
    ($t:ty, $nx:literal, $nu:literal) => {
        impl Model<$nx, $nu> for $t {
            const POSITION: [Option<usize>; 3] = <$t as Dynamics<f64, $nx, $nu>>::POSITION;
            fn step(&self, x: &[f64; $nx], u: &[f64; $nu], dt: f64) -> [f64; $nx] {
                Dynamics::<f64, $nx, $nu>::step(self, x, u, dt)
            }
            fn linearise(&self, x: &[f64; $nx], u: &[f64; $nu], dt: f64) -> Linear<$nx, $nu> {
                linearise_with(self, x, u, dt)
            }
            fn rest_control(&self) -> [f64; $nu] {
                Dynamics::<f64, $nx, $nu>::rest_control(self)
            }
            fn reach(
                &self,
                x: &[f64; $nx],
                bounds: &ControlBounds<f64, $nu>,
                t: f64,
            ) -> Option<f64> {
                Dynamics::<f64, $nx, $nu>::reach(self, x, bounds, t)
            }
        }
    };
}

unit_model!(Unicycle, 3, 2);
unit_model!(Dubins, 4, 2);

/// The quadcopter of the simulation (its `f32` mass and gravity), planned in `f64`.
impl Model<12, 4> for Quadcopter<f32> {
    const POSITION: [Option<usize>; 3] = <Quadcopter<f64> as Dynamics<f64, 12, 4>>::POSITION;
    fn step(&self, x: &[f64; 12], u: &[f64; 4], dt: f64) -> [f64; 12] {
        let m = Quadcopter {
            mass: self.mass as f64,
            gravity: self.gravity as f64,
        };
        m.step(x, u, dt)
    }
    fn linearise(&self, x: &[f64; 12], u: &[f64; 4], dt: f64) -> Linear<12, 4> {
        let m = Quadcopter {
            mass: Dual::constant(self.mass as f64),
            gravity: Dual::constant(self.gravity as f64),
        };
        linearise_with(&m, x, u, dt)
    }
    fn rest_control(&self) -> [f64; 4] {
        [self.hover_thrust() as f64, 0.0, 0.0, 0.0]
    }
    fn reach(&self, _x: &[f64; 12], _bounds: &ControlBounds<f64, 4>, _t: f64) -> Option<f64> {
        // The thrust does not bound the speed (dss-core's quadcopter gives no reach either).
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `linearise` against central differences of `step`, every entry of both Jacobians.
    fn check<M: Model<NX, NU>, const NX: usize, const NU: usize>(
        m: &M,
        x: [f64; NX],
        u: [f64; NU],
    ) {
        let dt = 0.1;
        let lin = m.linearise(&x, &u, dt);
        assert_eq!(
            lin.next,
            m.step(&x, &u, dt),
            "the dual step's value is the step"
        );
        let h = 1e-6;
        for k in 0..NX + NU {
            let (mut xp, mut xm, mut up, mut um) = (x, x, u, u);
            if k < NX {
                xp[k] += h;
                xm[k] -= h;
            } else {
                up[k - NX] += h;
                um[k - NX] -= h;
            }
            let (p, q) = (m.step(&xp, &up, dt), m.step(&xm, &um, dt));
            for i in 0..NX {
                let fd = (p[i] - q[i]) / (2.0 * h);
                let exact = if k < NX {
                    lin.a[i][k]
                } else {
                    lin.b[i][k - NX]
                };
                assert!(
                    (fd - exact).abs() < 1e-7 * (1.0 + fd.abs()),
                    "d next[{i}] / d var[{k}]: {exact} vs finite difference {fd}"
                );
            }
        }
    }

    #[test]
    fn jacobians_match_finite_differences_for_every_model() {
        check(&Unicycle, [0.3, -1.2, 0.8], [1.1, -0.4]);
        check(&Dubins, [0.3, -1.2, 0.8, 0.9], [0.5, 0.7]);
        let mut x = [0.0; 12];
        for (k, v) in x.iter_mut().enumerate() {
            *v = 0.1 * k as f64 - 0.35;
        }
        check(&Quadcopter::<f32>::default(), x, [10.5, 0.2, -0.3, 0.1]);
    }

    #[test]
    fn the_planning_step_is_the_cores_step() {
        let (x, u) = ([0.3f64, -1.2, 0.8], [1.1f64, -0.4]);
        let core = Dynamics::<f64, 3, 2>::step(&Unicycle, &x, &u, 0.1);
        assert_eq!(Model::step(&Unicycle, &x, &u, 0.1), core);
    }
}
