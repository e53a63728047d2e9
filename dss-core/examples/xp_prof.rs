//! Runs 20 stochastic-search iterations of the benchmark problem (M = 1024, H = 30, f32, one
//! obstacle on the way), for instruction-level profiling:
//! `valgrind --tool=callgrind target/release/examples/ss_profile [unicycle|dubins|quadcopter]
//! [mppi|tsallis|cem] [baseline|avx2|avx512]` (default: unicycle, mppi, the widest the CPU has).
//! Instructions per sample-step are callgrind's total over 20 x 1024 x 30 = 614,400.

#[path = "../benches/common/problems.rs"]
mod problems;

use dss_core::{Dynamics, Isa, NoiseKey, Shape};
use problems::{Problem, DT};

/// The sum of the best costs of 20 solves of `problem`, each from the start plan.
fn run<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    problem: Problem<f32, D, NX, NU>,
    shape: Shape<f32>,
    isa: Isa,
) -> f32 {
    let rollout = problem.rollout(DT as f32);
    let mut solver = problem.solver(shape);
    let mut best = 0.0;
    for tick in 0..(std::env::var("TICKS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20u32))
    {
        solver.reset(problem.start_plan);
        let key = NoiseKey {
            tick,
            ..NoiseKey::new(1)
        };
        best += solver
            .solve_on(isa, &rollout, key)
            .expect("finite")
            .best_cost;
    }
    best
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or(default.into());
    let shape = match arg(2, "mppi").as_str() {
        "tsallis" => Shape::tsallis_default(),
        "cem" => Shape::cem_default(),
        _ => Shape::Mppi { eta: 10.0 },
    };
    let isa = match arg(3, "").as_str() {
        "baseline" => Isa::Baseline,
        "avx2" => Isa::Avx2,
        "avx512" => Isa::Avx512,
        _ => Isa::best(),
    };
    let best = match arg(1, "unicycle").as_str() {
        "dubins" => run(problems::dubins(), shape, isa),
        "quadcopter" => run(problems::quadcopter(), shape, isa),
        _ => run(problems::unicycle(), shape, isa),
    };
    println!("{best}");
}
