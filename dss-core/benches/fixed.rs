//! One stochastic-search iteration for the unicycle at the paper's size (M = 1024, H = 30) in
//! `f32` and in fixed point ([`Fix32`], Q16.16), on the host.
//!
//! Besides criterion's report it prints, for each type, the median throughput over 31 rounds of
//! 20 MPPI iterations, `ss-iteration unicycle <type> M=1024 H=30: <N> sample-steps/s`
//! (sample-steps = M x H), and the ratio f32 / fixed.

#[path = "common/measure.rs"]
mod measure;
#[path = "common/problems.rs"]
mod problems;

use criterion::{criterion_group, Criterion};
use dss_core::{Fix32, Isa, Scalar, Shape};
use measure::{bench_group, median_iteration, rate, REPS, ROUNDS};
use problems::{H, M};

fn bench(c: &mut Criterion) {
    fn bench_type<S: Scalar>(c: &mut Criterion, name: &str) {
        let shapes = [
            ("mppi", measure::mppi()),
            ("tsallis", Shape::tsallis_default()),
        ];
        bench_group(c, &problems::unicycle::<S>(), name, &shapes);
    }
    bench_type::<f32>(c, "f32");
    bench_type::<Fix32>(c, "fix32");
}

/// Median sample-steps/s of one MPPI iteration in `S`, printed as the headline figure.
fn headline<S: Scalar>(name: &str) -> f64 {
    let median = median_iteration(&problems::unicycle::<S>(), Isa::best());
    let rate = rate(median);
    println!(
        "ss-iteration unicycle {name} M={M} H={H}: {rate:.0} sample-steps/s (median of {ROUNDS} x {REPS} iterations, {:.1} us per iteration)",
        median * 1e6
    );
    rate
}

criterion_group!(benches, bench);

fn main() {
    let f = headline::<f32>("f32");
    let x = headline::<Fix32>("fix32");
    println!(
        "ss-iteration unicycle M={M} H={H}: f32 / fix32 throughput ratio {:.2}",
        f / x
    );
    benches();
    Criterion::default().configure_from_args().final_summary();
}
