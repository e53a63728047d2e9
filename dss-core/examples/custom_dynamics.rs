//! Your own robot model: a double integrator (a holonomic base or a point-mass drone in the
//! plane, accelerations in, positions and velocities out) driven by single-agent MPC to a goal
//! behind a disc: `cargo run --release -p dss-core --example custom_dynamics`.
//!
//! A model is one `derivative_lanes` written over `L` lanes (one lane per sample: the search
//! rolls out `LANES` samples at once, and the one-robot `derivative` / `step` are that with one
//! lane), plus where its position is. `dss-core/tests/examples.rs` runs [`run`] and checks that
//! the robot arrives without touching the disc.

use dss_core::{
    ControlBounds, Dynamics, Mpc, NoiseKey, Obstacle, Scalar, Shape, SsConfig, TrackingCost,
};

/// State `[px, py, vx, vy]` (m, m/s), control `[ax, ay]` (m/s^2).
#[derive(Clone, Copy, Debug, Default)]
pub struct DoubleIntegrator;

impl<S: Scalar> Dynamics<S, 4, 2> for DoubleIntegrator {
    /// The position is the first two states; no height.
    const POSITION: [Option<usize>; 3] = [Some(0), Some(1), None];

    #[inline(always)]
    fn derivative_lanes<const L: usize>(&self, x: &[[S; L]; 4], u: &[[S; L]; 2]) -> [[S; L]; 4] {
        [x[2], x[3], u[0], u[1]]
    }

    /// Braking to a standstill (a fault) keeps the position and zeroes the velocity.
    fn stopped(&self, x: &[S; 4]) -> [S; 4] {
        [x[0], x[1], S::ZERO, S::ZERO]
    }
}

/// Control period (s), the search's horizon (steps) and samples.
const DT: f32 = 0.05;
const H: usize = 30;
const M: usize = 256;

/// What a run did.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Ticks until the robot was within 5 cm of the goal (`None`: it did not arrive).
    pub arrived_at: Option<u32>,
    /// Least clearance between the robot's disc and the obstacle over the run (m).
    pub min_clearance: f32,
    /// The path, one position per tick.
    pub path: Vec<[f32; 2]>,
}

/// From rest at (-2, 0) to (2, 0) around a disc of 0.4 m at (0, 0.05), 300 ticks.
pub fn run() -> Outcome {
    let goal = [2.0f32, 0.0, 0.0, 0.0];
    // Position error weighs, velocity only at the end (arrive at rest); small control effort.
    let mut cost = TrackingCost::<f32, 4, 2, 1>::new(
        [1.0, 1.0, 0.0, 0.0],
        [20.0, 20.0, 5.0, 5.0],
        [0.01, 0.01],
        goal,
    );
    cost.agent_radius = 0.15;
    let disc = Obstacle::Circle {
        center: [0.0, 0.05],
        radius: 0.4,
    };
    cost.add_obstacle(disc).expect("room for one obstacle");
    let mut ss = SsConfig::new(M, H, 4, [1.0, 1.0]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([2.0, 2.0]));
    let mut mpc: Mpc<f32, DoubleIntegrator, 4, 2, 1, H, M> =
        Mpc::new(DoubleIntegrator, cost, DT, ss).expect("a valid configuration");

    let mut x = [-2.0f32, 0.0, 0.0, 0.0];
    let mut outcome = Outcome {
        arrived_at: None,
        min_clearance: f32::INFINITY,
        path: vec![[x[0], x[1]]],
    };
    for tick in 0..300u32 {
        let key = NoiseKey {
            tick,
            ..NoiseKey::new(7)
        };
        let solution = mpc.tick(&x, key).expect("the state is finite");
        x = DoubleIntegrator.step(&x, &solution.control, DT);
        outcome.path.push([x[0], x[1]]);
        let centre_distance = (x[0] * x[0] + (x[1] - 0.05) * (x[1] - 0.05)).sqrt();
        outcome.min_clearance = outcome.min_clearance.min(centre_distance - 0.4 - 0.15);
        let to_goal = ((x[0] - goal[0]).powi(2) + (x[1] - goal[1]).powi(2)).sqrt();
        if outcome.arrived_at.is_none() && to_goal < 0.05 {
            outcome.arrived_at = Some(tick + 1);
        }
    }
    outcome
}

#[allow(dead_code)] // `dss-core/tests/examples.rs` includes this file for `run`.
fn main() {
    let o = run();
    let end = o.path.last().expect("a path");
    println!(
        "double integrator: arrived at tick {:?}, ends at ({:.3}, {:.3}), least clearance to the disc {:.3} m",
        o.arrived_at, end[0], end[1], o.min_clearance
    );
    if o.arrived_at.is_none() || o.min_clearance <= 0.0 {
        std::process::exit(1);
    }
}
