//! How the benches time a benchmark problem: the headline median of one MPPI iteration and a
//! criterion group with one function per shape. Included with `#[path]` by benches/ss.rs and
//! benches/fixed.rs.

use crate::problems::{Problem, H, M};
use criterion::{black_box, Criterion};
use dss_core::{Dynamics, Isa, NoiseKey, Scalar, Shape};
use std::time::Instant;

/// Iterations per timed round of the headline.
pub const REPS: u32 = 20;
/// Timed rounds of the headline; their median is the figure.
pub const ROUNDS: u32 = 31;

/// MPPI's temperature in the benches.
pub fn mppi<S: Scalar>() -> Shape<S> {
    Shape::Mppi {
        eta: S::from_f64(10.0),
    }
}

/// Median seconds of one MPPI iteration of `problem` on `isa`, over [`ROUNDS`] rounds of
/// [`REPS`] iterations, each from the start plan.
pub fn median_iteration<S: Scalar, D: Dynamics<S, NX, NU>, const NX: usize, const NU: usize>(
    problem: &Problem<S, D, NX, NU>,
    isa: Isa,
) -> f64 {
    let rollout = problem.rollout(S::from_f64(crate::problems::DT));
    let mut s = problem.solver(mppi());
    let mut per_iteration = Vec::with_capacity(ROUNDS as usize);
    for round in 0..ROUNDS {
        let start = Instant::now();
        for r in 0..REPS {
            let key = NoiseKey {
                tick: round * REPS + r,
                ..NoiseKey::new(2)
            };
            s.reset(problem.start_plan);
            black_box(s.solve_on(isa, &rollout, key).expect("finite input"));
        }
        per_iteration.push(start.elapsed().as_secs_f64() / REPS as f64);
    }
    per_iteration.sort_by(|a, b| a.total_cmp(b));
    per_iteration[per_iteration.len() / 2]
}

/// Sample-steps per second at `seconds` per iteration.
pub fn rate(seconds: f64) -> f64 {
    (M * H) as f64 / seconds
}

/// The criterion group `ss-iteration <model> <type> M=1024 H=30`: one function per shape, each
/// iteration from the start plan on the widest instruction set the CPU has.
pub fn bench_group<S: Scalar, D: Dynamics<S, NX, NU>, const NX: usize, const NU: usize>(
    c: &mut Criterion,
    problem: &Problem<S, D, NX, NU>,
    type_name: &str,
    shapes: &[(&str, Shape<S>)],
) {
    let rollout = problem.rollout(S::from_f64(crate::problems::DT));
    let title = format!("ss-iteration {} {type_name} M={M} H={H}", problem.name);
    let mut group = c.benchmark_group(title);
    group.throughput(criterion::Throughput::Elements((M * H) as u64));
    for &(name, shape) in shapes {
        let mut s = problem.solver(shape);
        let mut tick = 0u32;
        group.bench_function(name, |b| {
            b.iter(|| {
                tick = tick.wrapping_add(1);
                let key = NoiseKey {
                    tick,
                    ..NoiseKey::new(1)
                };
                s.reset(problem.start_plan);
                black_box(
                    s.solve_on(Isa::best(), black_box(&rollout), key)
                        .expect("finite input"),
                )
            })
        });
    }
    group.finish();
}
