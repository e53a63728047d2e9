//! One stochastic-search iteration for the unicycle at the paper's size (M = 1024, H = 30, f32).
//!
//! Besides criterion's report it prints one line with the median throughput:
//! `ss-iteration unicycle f32 M=1024 H=30: <N> sample-steps/s` (sample-steps = M x H).

use criterion::{black_box, criterion_group, Criterion};
use dss_core::{NoiseKey, Obstacle, Shape, SingleAgent, Solver, SsConfig, TrackingCost, Unicycle};
use std::time::Instant;

const M: usize = 1024;
const H: usize = 30;
/// Every measured iteration starts from the same plan (straight ahead at 0.5 m/s), so that
/// each one does the same work.
const START_PLAN: [f32; 2] = [0.5, 0.0];

fn problem_cost() -> TrackingCost<f32, 3, 2, 4> {
    let mut cost = TrackingCost::new(
        [0.8, 0.8, 0.0],
        [10.0, 10.0, 0.0],
        [0.1, 0.05],
        [3.0, 0.0, 0.0],
    );
    cost.agent_radius = 0.1;
    cost.add_obstacle(Obstacle::Circle {
        center: [1.5, 0.0],
        radius: 0.4,
    })
    .expect("capacity 4");
    cost
}

fn solver(shape: Shape<f32>) -> Solver<f32, 2, 1, H, M> {
    let mut config = SsConfig::new(M, H, 1, [0.8, 0.8]);
    config.shape = shape;
    Solver::new(config).expect("valid config")
}

fn bench(c: &mut Criterion) {
    let cost = problem_cost();
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: 0.02,
        x0: [0.0, 0.0, 0.0],
    };
    let mut group = c.benchmark_group("ss-iteration unicycle f32 M=1024 H=30");
    group.throughput(criterion::Throughput::Elements((M * H) as u64));
    for (name, shape) in [
        ("mppi", Shape::Mppi { eta: 10.0 }),
        ("tsallis", Shape::tsallis_default()),
        ("cem", Shape::cem_default()),
    ] {
        let mut s = solver(shape);
        let mut tick = 0u32;
        group.bench_function(name, |b| {
            b.iter(|| {
                tick = tick.wrapping_add(1);
                let key = NoiseKey {
                    tick,
                    ..NoiseKey::new(1)
                };
                s.reset(START_PLAN);
                black_box(s.solve(black_box(&problem), key).expect("finite input"))
            })
        });
    }
    group.finish();
}

/// Median of repeated timings of one MPPI iteration, printed as the headline figure.
fn headline() {
    let cost = problem_cost();
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: 0.02,
        x0: [0.0, 0.0, 0.0],
    };
    let mut s = solver(Shape::Mppi { eta: 10.0 });
    let reps = 20;
    let mut per_iteration = Vec::with_capacity(31);
    for round in 0..31u32 {
        let start = Instant::now();
        for r in 0..reps {
            let key = NoiseKey {
                tick: round * reps + r,
                ..NoiseKey::new(2)
            };
            s.reset(START_PLAN);
            black_box(s.solve(&problem, key).expect("finite input"));
        }
        per_iteration.push(start.elapsed().as_secs_f64() / reps as f64);
    }
    per_iteration.sort_by(|a, b| a.total_cmp(b));
    let median = per_iteration[per_iteration.len() / 2];
    println!(
        "ss-iteration unicycle f32 M={M} H={H}: {:.0} sample-steps/s (median of 31 x {reps} iterations, {:.1} us per iteration)",
        (M * H) as f64 / median,
        median * 1e6
    );
}

criterion_group!(benches, bench);

fn main() {
    headline();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
