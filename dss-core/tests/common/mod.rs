//! Helpers shared by dss-core's integration tests (`mod common;`); each test uses a part.
#![allow(dead_code)]

use dss_core::cost::segment_enters_ball;
use dss_core::{
    ControlBounds, LaneScores, Rollout, Scalar, Shape, SolveError, Solver, SsConfig, TrackingCost,
    LANES,
};

/// One shape of each kind: MPPI at temperature `eta`, Tsallis and hard CEM at their defaults,
/// soft CEM with elite fraction `soft_elite` and steepness 10.
pub fn every_shape<S: Scalar>(eta: f64, soft_elite: f64) -> [Shape<S>; 4] {
    [
        Shape::Mppi {
            eta: S::from_f64(eta),
        },
        Shape::tsallis_default(),
        Shape::cem_default(),
        Shape::CemSoft {
            elite: S::from_f64(soft_elite),
            steepness: S::from_f64(10.0),
        },
    ]
}

/// The unicycle's tracking cost in the agent tests: Q = (0.8, 0.8, 0), Qf = (10, 10, 0),
/// R = (0.1, 0.05), to the position `goal` with the heading free; zero agent radius, no
/// obstacles.
pub fn unicycle_cost<S: Scalar, const NO: usize>(goal: [S; 2]) -> TrackingCost<S, 3, 2, NO> {
    let f = S::from_f64;
    TrackingCost::new(
        [f(0.8), f(0.8), S::ZERO],
        [f(10.0), f(10.0), S::ZERO],
        [f(0.1), f(0.05)],
        [goal[0], goal[1], S::ZERO],
    )
}

/// The unicycle's search in the agent tests: `samples` samples over `horizon` steps,
/// `iterations` iterations, sigma = (0.8, 0.8), Tsallis, controls within (1.5 m/s, 3 rad/s).
pub fn unicycle_ss<S: Scalar>(samples: usize, horizon: usize, iterations: usize) -> SsConfig<S, 2> {
    let f = S::from_f64;
    let mut ss = SsConfig::new(samples, horizon, iterations, [f(0.8), f(0.8)]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([f(1.5), f(3.0)]));
    ss
}

/// Horizon of the swarm tests' agents (the paper's T_MPC).
pub const SWARM_HORIZON: usize = 30;
/// Control period of the swarm tests in seconds.
pub const SWARM_DT: f64 = 0.02;
/// Control ticks of a swarm test run.
pub const SWARM_TICKS: u32 = 400;
/// Radius of the swarm tests' agents in metres.
pub const AGENT_RADIUS: f64 = 0.1;
/// Distance from its goal (m) under which a swarm agent counts as arrived.
pub const SWARM_TOLERANCE: f64 = 0.15;

/// The two-agent head-on swap: starts at (0, 0) heading east and (3, 0) heading west, each
/// agent's goal the other's start.
pub fn head_on<S: Scalar>() -> (Vec<[S; 3]>, Vec<[S; 2]>) {
    let starts = [[0.0, 0.0, 0.0], [3.0, 0.0, core::f64::consts::PI]];
    let goals = [[3.0, 0.0], [0.0, 0.0]];
    (
        starts.iter().map(|s| s.map(S::from_f64)).collect(),
        goals.iter().map(|g| g.map(S::from_f64)).collect(),
    )
}

/// Inter-agent collisions on the executed motion from `before` to `after`, checked
/// continuously for agents of radius `radius`.
pub fn pair_collisions<S: Scalar>(before: &[[S; 3]], after: &[[S; 3]], radius: S) -> u32 {
    let mut hits = 0;
    for a in 0..before.len() {
        for b in a + 1..before.len() {
            let rel0 = [before[a][0] - before[b][0], before[a][1] - before[b][1]];
            let rel1 = [after[a][0] - after[b][0], after[a][1] - after[b][1]];
            let reach = S::from_f64(2.0) * radius;
            hits += segment_enters_ball(&rel0, &rel1, &[S::ZERO, S::ZERO], reach) as u32;
        }
    }
    hits
}

/// A stateless rollout that scores every step of a sample by its control alone: `(cost,
/// collisions)`.
pub struct PerStep<F>(pub F);

impl<S: Scalar, const NU: usize, F: Fn([S; NU]) -> (S, u32)> Rollout<S, NU, 1> for PerStep<F> {
    type State = ();
    fn check_input(&self) -> Result<(), SolveError> {
        Ok(())
    }
    fn initial(&self) {}
    fn step(
        &self,
        _t: usize,
        _state: &mut (),
        u: &[[[S; LANES]; NU]; 1],
        scores: &mut LaneScores<S>,
    ) {
        for l in 0..LANES {
            let (cost, collisions) = (self.0)(core::array::from_fn(|j| u[0][j][l]));
            scores.cost[l] += cost;
            scores.collisions[l] += collisions;
        }
    }
    fn terminal(&self, _state: &(), _scores: &mut LaneScores<S>) {}
}

/// The largest distance of a single-block plan's controls from `target`.
pub fn plan_error<const H: usize, const M: usize>(
    s: &Solver<f64, 2, 1, H, M>,
    target: [f64; 2],
) -> f64 {
    s.plan(0)
        .iter()
        .map(|u| ((u[0] - target[0]).powi(2) + (u[1] - target[1]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}
