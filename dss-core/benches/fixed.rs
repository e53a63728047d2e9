//! One stochastic-search iteration for the unicycle at the paper's size (M = 1024, H = 30) in
//! `f32` and in fixed point ([`Fix32`], Q16.16), on the host.
//!
//! Besides criterion's report it prints, for each type, the median throughput over 31 rounds of
//! 20 MPPI iterations, `ss-iteration unicycle <type> M=1024 H=30: <N> sample-steps/s`
//! (sample-steps = M x H), and the ratio f32 / fixed.

use criterion::{black_box, criterion_group, Criterion};
use dss_core::{
    Fix32, NoiseKey, Obstacle, Scalar, Shape, SingleAgent, Solver, SsConfig, TrackingCost, Unicycle,
};
use std::time::Instant;

const M: usize = 1024;
const H: usize = 30;

fn problem_cost<S: Scalar>() -> TrackingCost<S, 3, 2, 4> {
    let f = S::from_f64;
    let mut cost = TrackingCost::new(
        [f(0.8), f(0.8), S::ZERO],
        [f(10.0), f(10.0), S::ZERO],
        [f(0.1), f(0.05)],
        [f(3.0), S::ZERO, S::ZERO],
    );
    cost.agent_radius = f(0.1);
    cost.add_obstacle(Obstacle::Circle {
        center: [f(1.5), S::ZERO],
        radius: f(0.4),
    })
    .expect("capacity 4");
    cost
}

fn solver<S: Scalar>(shape: Shape<S>) -> Solver<S, 2, 1, H, M> {
    let mut config = SsConfig::new(M, H, 1, [S::from_f64(0.8); 2]);
    config.shape = shape;
    Solver::new(config).expect("valid config")
}

/// Every measured iteration starts from the same plan (straight ahead at 0.5 m/s).
fn start_plan<S: Scalar>() -> [S; 2] {
    [S::from_f64(0.5), S::ZERO]
}

fn bench_type<S: Scalar>(c: &mut Criterion, name: &str) {
    let cost = problem_cost::<S>();
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: S::from_f64(0.02),
        x0: [S::ZERO; 3],
    };
    let mut group = c.benchmark_group(format!("ss-iteration unicycle {name} M=1024 H=30"));
    group.throughput(criterion::Throughput::Elements((M * H) as u64));
    for (shape_name, shape) in [
        (
            "mppi",
            Shape::Mppi {
                eta: S::from_f64(10.0),
            },
        ),
        ("tsallis", Shape::tsallis_default()),
    ] {
        let mut s = solver::<S>(shape);
        let mut tick = 0u32;
        group.bench_function(shape_name, |b| {
            b.iter(|| {
                tick = tick.wrapping_add(1);
                let key = NoiseKey {
                    tick,
                    ..NoiseKey::new(1)
                };
                s.reset(start_plan());
                black_box(s.solve(black_box(&problem), key).expect("finite input"))
            })
        });
    }
    group.finish();
}

fn bench(c: &mut Criterion) {
    bench_type::<f32>(c, "f32");
    bench_type::<Fix32>(c, "fix32");
}

/// Median sample-steps/s of one MPPI iteration in `S`, printed as the headline figure.
fn headline<S: Scalar>(name: &str) -> f64 {
    let cost = problem_cost::<S>();
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: S::from_f64(0.02),
        x0: [S::ZERO; 3],
    };
    let mut s = solver::<S>(Shape::Mppi {
        eta: S::from_f64(10.0),
    });
    let reps = 20;
    let mut per_iteration = Vec::with_capacity(31);
    for round in 0..31u32 {
        let start = Instant::now();
        for r in 0..reps {
            let key = NoiseKey {
                tick: round * reps + r,
                ..NoiseKey::new(2)
            };
            s.reset(start_plan());
            black_box(s.solve(&problem, key).expect("finite input"));
        }
        per_iteration.push(start.elapsed().as_secs_f64() / reps as f64);
    }
    per_iteration.sort_by(|a, b| a.total_cmp(b));
    let median = per_iteration[per_iteration.len() / 2];
    let rate = (M * H) as f64 / median;
    println!(
        "ss-iteration unicycle {name} M={M} H={H}: {rate:.0} sample-steps/s (median of 31 x {reps} iterations, {:.1} us per iteration)",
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
