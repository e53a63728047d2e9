//! Continuous-time dynamics `dx/dt = F(x, u)`, integrated with explicit Euler at a fixed `dt`.

mod dubins;
mod quadcopter;
mod unicycle;

pub use dubins::Dubins;
pub use quadcopter::Quadcopter;
pub use unicycle::Unicycle;

use crate::scalar::Scalar;

/// A robot model with `NX` states and `NU` controls.
pub trait Dynamics<S: Scalar, const NX: usize, const NU: usize> {
    /// `F(x, u)`, the time derivative of the state.
    fn derivative(&self, x: &[S; NX], u: &[S; NU]) -> [S; NX];

    /// Position of the robot's reference point in metres, `[x, y, z]` (`z = 0` for planar
    /// models); collision checks use it.
    fn position(&self, x: &[S; NX]) -> [S; 3];

    /// The control that holds the robot at rest (hover thrust for a quadcopter, zero for
    /// ground robots); plans start from it.
    fn rest_control(&self) -> [S; NU] {
        [S::ZERO; NU]
    }

    /// One explicit Euler step: `x + dt * F(x, u)`.
    #[inline]
    fn step(&self, x: &[S; NX], u: &[S; NU], dt: S) -> [S; NX] {
        let dx = self.derivative(x, u);
        let mut next = *x;
        for (n, d) in next.iter_mut().zip(dx.iter()) {
            *n += dt * *d;
        }
        next
    }
}
