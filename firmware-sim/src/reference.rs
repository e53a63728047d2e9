//! The reference problem: a fixed, seeded single-agent MPC solve whose plan must be
//! bit-identical on every target and on the host.

use crate::scalar::c;
use dss_core::{
    NoiseKey, Obstacle, Scalar, Shape, SingleAgent, Solver, SsConfig, TrackingCost, Unicycle,
};

/// Horizon of the reference problem (the paper's T_MPC).
pub const HORIZON: usize = 30;
/// Samples of the reference problem (the paper's M).
pub const SAMPLES: usize = 1024;

/// The reference problem's solver type: unicycle controls, one block.
pub type ReferenceSolver<S> = Solver<S, 2, 1, HORIZON, SAMPLES>;

/// The paper's unicycle tracking cost towards (3, 0), agent radius 0.1 m, without obstacles.
pub(crate) fn unicycle_cost<S: Scalar>() -> TrackingCost<S, 3, 2, 1> {
    let mut cost = TrackingCost::new(
        [c(0.8), c(0.8), c(0.0)],
        [c(10.0), c(10.0), c(0.0)],
        [c(0.1), c(0.05)],
        [c(3.0), c(0.0), c(0.0)],
    );
    cost.agent_radius = c(0.1);
    cost
}

/// Solves the reference problem (a unicycle at the origin, goal (3, 0), a disc obstacle at
/// (1.5, 0.05) of radius 0.4, paper weights, Tsallis, 2 SS iterations, seed 7) into `solver`'s
/// plan. Deterministic: the same bits on every target (per number type).
pub fn solve_reference<S: Scalar>(
    solver: &mut ReferenceSolver<S>,
) -> Result<(), dss_core::SolveError> {
    let mut cost = unicycle_cost::<S>();
    // Capacity 1 holds the one obstacle.
    let _ = cost.add_obstacle(Obstacle::Circle {
        center: [c(1.5), c(0.05)],
        radius: c(0.4),
    });
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: c(0.02),
        x0: [S::ZERO; 3],
    };
    solver.reset([S::ZERO; 2]);
    solver.solve(&problem, NoiseKey::new(7)).map(|_| ())
}

/// The reference solver's configuration.
pub fn reference_config<S: Scalar>() -> SsConfig<S, 2> {
    let mut config = SsConfig::new(SAMPLES, HORIZON, 2, [c(0.8), c(0.8)]);
    config.shape = Shape::tsallis_default();
    config
}
