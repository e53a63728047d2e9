//! Helpers shared by dss-core's integration tests (`mod common;`); each test uses a part.
#![allow(dead_code)]

use dss_core::{ControlBounds, Scalar, Shape, SsConfig, TrackingCost};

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
