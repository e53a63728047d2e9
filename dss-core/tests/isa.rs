//! Every instruction set the CPU has computes the same bits as the baseline: the same plans and
//! the same status after two iterations, for each model and shape, with bounds and obstacles.

mod common;
#[path = "../benches/common/problems.rs"]
mod problems;

use common::every_shape;
use dss_core::{
    ControlBounds, Dynamics, Isa, NoiseKey, Obstacle, Quadcopter, Solver, SsConfig, SsStatus,
};
use problems::{cylinder, disc, Problem};

const M: usize = 200;
const H: usize = 12;

/// Plans (as bits) and status of a few solves of `problem` on `isa`.
fn solve_on<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    isa: Isa,
    problem: &Problem<f32, D, NX, NU>,
) -> Vec<(Vec<u32>, SsStatus<f32>)> {
    let mut out = Vec::new();
    for shape in every_shape(2.0, 0.2) {
        let mut config = SsConfig::new(M, H, 2, problem.sigma);
        config.shape = shape;
        config.bounds = Some(ControlBounds::symmetric(problem.sigma.map(|s| 2.0 * s)));
        let mut solver = Solver::<f32, NU, 1, H, M>::new(config).expect("valid");
        solver.reset(problem.start_plan);
        for tick in 0..3 {
            let key = NoiseKey {
                tick,
                ..NoiseKey::new(9)
            };
            let status = solver
                .solve_on(isa, &problem.rollout(0.05), key)
                .expect("finite");
            let bits = solver.plan(0).iter().flatten().map(|v| v.to_bits());
            out.push((bits.collect(), status));
            solver.shift();
        }
    }
    out
}

fn every_isa_matches<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    problem: Problem<f32, D, NX, NU>,
) {
    let baseline = solve_on(Isa::Baseline, &problem);
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        let results = solve_on(isa, &problem);
        for (k, (a, b)) in baseline.iter().zip(results.iter()).enumerate() {
            assert_eq!(a.0, b.0, "{isa:?}: plan of solve {k}");
            assert_eq!(a.1.best_cost.to_bits(), b.1.best_cost.to_bits(), "{isa:?}");
            assert_eq!(a.1, b.1, "{isa:?}: status of solve {k}");
        }
    }
}

/// Three discs around the planar robots' way.
const DISCS: [Obstacle<f64>; 3] = [
    disc([0.6, 0.05], 0.2),
    disc([1.2, -0.3], 0.15),
    disc([0.3, 0.6], 0.25),
];

#[test]
fn unicycle_bits_on_every_isa() {
    let goal = [2.0, 0.3, 0.0];
    every_isa_matches(Problem::unicycle([10.0; 3], goal, [0.0, 0.0, 0.3]).around(&DISCS));
}

#[test]
fn dubins_bits_on_every_isa() {
    let (goal, x0) = ([2.0, 0.3, 0.0, 0.0], [0.0, 0.0, -0.2, 0.5]);
    every_isa_matches(Problem::dubins([10.0; 4], goal, x0).around(&DISCS));
}

#[test]
fn quadcopter_bits_on_every_isa() {
    let obstacle = cylinder([1.0, 0.0], 0.3, [0.0, 1.5]);
    let problem =
        Problem::<f32, Quadcopter<f32>, 12, 4>::quadcopter([1.0; 12], [10.0; 12], [2.0, 0.0, 1.0]);
    every_isa_matches(problem.around(&[obstacle]));
}
