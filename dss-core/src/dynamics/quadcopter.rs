//! Quadcopter after Sabatino (2015), "Quadrotor control: modeling, nonlinear control design,
//! and simulation", with the paper's choice of inputs.
//!
//! State (12): `[px, py, pz, vx, vy, vz, phi, theta, psi, dphi, dtheta, dpsi]`: position and
//! velocity in an inertial frame with `z` **up** (Sabatino writes NED; we flip `z` so that
//! altitude is positive), roll/pitch/yaw (Z-Y-X Euler angles) and their rates.
//! Control (4): `[f, a_phi, a_theta, a_psi]`: total thrust in newtons along the body `z` axis
//! and the three Euler-angle accelerations, which the paper uses as inputs in place of the
//! body torques (the attitude loop is taken as ideal).
//!
//! Translational dynamics: `m dv/dt = R(phi, theta, psi) [0, 0, f] - [0, 0, m g]`, i.e.
//! `ax = f/m (cos phi sin theta cos psi + sin phi sin psi)`,
//! `ay = f/m (cos phi sin theta sin psi - sin phi cos psi)`,
//! `az = f/m cos phi cos theta - g`.
//! The paper gives no mass: we use `m = 1 kg` and `g = 9.81 m/s^2` (both fields are public), so
//! the hover thrust is 9.81 N and the paper's thrust sampling std of 2 N is about 20 % of it.

use super::Dynamics;
use crate::scalar::Scalar;

/// Sabatino quadcopter with Euler-angle accelerations as inputs (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadcopter<S> {
    /// Mass in kg (default 1).
    pub mass: S,
    /// Gravitational acceleration in m/s^2 (default 9.81).
    pub gravity: S,
}

impl<S: Scalar> Default for Quadcopter<S> {
    fn default() -> Self {
        Self {
            mass: S::ONE,
            gravity: S::from_f64(9.81),
        }
    }
}

impl<S: Scalar> Quadcopter<S> {
    /// Thrust that balances gravity, `m g`.
    pub fn hover_thrust(&self) -> S {
        self.mass * self.gravity
    }
}

impl<S: Scalar> Dynamics<S, 12, 4> for Quadcopter<S> {
    const POSITION: [Option<usize>; 3] = [Some(0), Some(1), Some(2)];

    /// Hovering in place, level, at the same heading (velocities, roll, pitch and rates zeroed).
    fn stopped(&self, x: &[S; 12]) -> [S; 12] {
        let mut s = [S::ZERO; 12];
        s[..3].copy_from_slice(&x[..3]);
        s[8] = x[8];
        s
    }

    #[inline(always)]
    fn derivative_lanes<const L: usize>(&self, x: &[[S; L]; 12], u: &[[S; L]; 4]) -> [[S; L]; 12] {
        let (sphi, cphi) = S::sin_cos_lanes(&x[6]);
        let (sth, cth) = S::sin_cos_lanes(&x[7]);
        let (spsi, cpsi) = S::sin_cos_lanes(&x[8]);
        let mut d = [[S::ZERO; L]; 12];
        for l in 0..L {
            let f_m = u[0][l] / self.mass;
            d[0][l] = x[3][l];
            d[1][l] = x[4][l];
            d[2][l] = x[5][l];
            d[3][l] = f_m * (cphi[l] * sth[l] * cpsi[l] + sphi[l] * spsi[l]);
            d[4][l] = f_m * (cphi[l] * sth[l] * spsi[l] - sphi[l] * cpsi[l]);
            d[5][l] = f_m * cphi[l] * cth[l] - self.gravity;
            d[6][l] = x[9][l];
            d[7][l] = x[10][l];
            d[8][l] = x[11][l];
            d[9][l] = u[1][l];
            d[10][l] = u[2][l];
            d[11][l] = u[3][l];
        }
        d
    }

    fn rest_control(&self) -> [S; 4] {
        [self.hover_thrust(), S::ZERO, S::ZERO, S::ZERO]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_is_an_equilibrium() {
        let quad = Quadcopter::<f64>::default();
        let mut x = [0.0f64; 12];
        x[0] = 1.0;
        x[2] = 2.0;
        x[8] = 0.7; // any yaw hovers
        let start = x;
        let u = quad.rest_control();
        // Fewer steps under Miri (it interprets every one of them).
        for _ in 0..if cfg!(miri) { 25 } else { 500 } {
            x = quad.step(&x, &u, 0.02);
        }
        for (a, b) in x.iter().zip(start.iter()) {
            assert!((a - b).abs() < 1e-12, "{x:?}");
        }
    }

    #[test]
    fn free_fall_matches_the_euler_closed_form() {
        // f = 0: vz_k = -g k dt and z_k = z0 - g dt^2 k (k - 1) / 2 under explicit Euler.
        let quad = Quadcopter::<f64>::default();
        let (dt, k, z0) = (0.02, 50, 10.0);
        let mut x = [0.0f64; 12];
        x[2] = z0;
        for _ in 0..k {
            x = quad.step(&x, &[0.0; 4], dt);
        }
        let kf = k as f64;
        assert!((x[5] + 9.81 * kf * dt).abs() < 1e-12);
        assert!((x[2] - (z0 - 9.81 * dt * dt * kf * (kf - 1.0) / 2.0)).abs() < 1e-12);
        assert_eq!((x[0], x[1]), (0.0, 0.0));
    }

    #[test]
    fn pitch_accelerates_forward_and_roll_sideways() {
        let quad = Quadcopter::<f64>::default();
        let mut x = [0.0f64; 12];
        x[7] = 0.1; // pitch up (nose down in z-up, x-forward): thrust tilts towards +x
        let d = quad.derivative(&x, &[quad.hover_thrust(), 0.0, 0.0, 0.0]);
        assert!((d[3] - 9.81 * 0.1f64.sin()).abs() < 1e-12);
        assert!(d[4].abs() < 1e-15);
        let mut x = [0.0f64; 12];
        x[6] = 0.1; // roll: thrust tilts towards -y
        let d = quad.derivative(&x, &[quad.hover_thrust(), 0.0, 0.0, 0.0]);
        assert!((d[4] + 9.81 * 0.1f64.sin()).abs() < 1e-12);
    }

    #[test]
    fn euler_accelerations_integrate_the_angles() {
        // Constant a_psi: psi_k = dt^2 a k (k - 1) / 2 under explicit Euler.
        let quad = Quadcopter::<f64>::default();
        let mut x = [0.0f64; 12];
        let (a, dt, k) = (0.3, 0.02, 40);
        let u = [quad.hover_thrust(), 0.0, 0.0, a];
        for _ in 0..k {
            x = quad.step(&x, &u, dt);
        }
        let kf = k as f64;
        assert!((x[11] - a * dt * kf).abs() < 1e-12);
        assert!((x[8] - a * dt * dt * kf * (kf - 1.0) / 2.0).abs() < 1e-12);
        assert!(x[2].abs() < 1e-12, "yaw alone keeps the altitude");
    }
}
