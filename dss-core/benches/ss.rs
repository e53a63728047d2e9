//! One stochastic-search iteration per model at the paper's size (M = 1024, H = 30, f32).
//!
//! Besides criterion's report it prints one line per model with the median throughput of MPPI
//! iterations on the widest instruction set the CPU has, and one line per narrower set for the
//! unicycle (sample-steps = M x H):
//! `ss-iteration unicycle f32 M=1024 H=30: <N> sample-steps/s`.

#[path = "common/measure.rs"]
mod measure;
#[path = "common/problems.rs"]
mod problems;

use criterion::{criterion_group, Criterion};
use dss_core::{Dynamics, Isa, Shape, LANES};
use measure::{bench_group, median_iteration, rate, REPS, ROUNDS};
use problems::{Problem, H, M};

/// Prints the median throughput of one MPPI iteration of `problem` on `isa`.
fn headline<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    problem: &Problem<f32, D, NX, NU>,
    isa: Isa,
    tag: &str,
) {
    let median = median_iteration(problem, isa);
    println!(
        "ss-iteration {} f32 M={M} H={H}{tag}: {:.0} sample-steps/s (MPPI, {isa:?}, {LANES} lanes; median of {ROUNDS} x {REPS} iterations, {:.1} us per iteration)",
        problem.name,
        rate(median),
        median * 1e6
    );
}

fn bench(c: &mut Criterion) {
    let shapes = [
        ("mppi", measure::mppi::<f32>()),
        ("tsallis", Shape::tsallis_default()),
        ("cem", Shape::cem_default()),
    ];
    bench_group(c, &problems::unicycle(), "f32", &shapes);
    bench_group(c, &problems::dubins(), "f32", &shapes);
    bench_group(c, &problems::quadcopter(), "f32", &shapes);
}

criterion_group!(benches, bench);

fn main() {
    let best = Isa::best();
    headline(&problems::unicycle(), best, "");
    headline(&problems::dubins(), best, "");
    headline(&problems::quadcopter(), best, "");
    for isa in Isa::ALL.into_iter().filter(|i| i.available() && *i != best) {
        headline(&problems::unicycle(), isa, &format!(" [{isa:?}]"));
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
