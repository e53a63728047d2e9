//! One stochastic-search iteration per model at the paper's size (M = 1024, H = 30, f32).
//!
//! Besides criterion's report it prints one line per model with the median throughput of MPPI
//! iterations on the widest instruction set the CPU has, and one line per narrower set for the
//! unicycle (sample-steps = M x H):
//! `ss-iteration unicycle f32 M=1024 H=30: <N> sample-steps/s`.

use criterion::{black_box, criterion_group, Criterion};
use dss_core::{
    Dubins, Dynamics, Isa, NoiseKey, Obstacle, Quadcopter, Rollout, Shape, SingleAgent, Solver,
    SsConfig, TrackingCost, Unicycle, LANES,
};
use std::time::Instant;

const M: usize = 1024;
const H: usize = 30;
const DT: f32 = 0.02;

/// One model's benchmark problem: weights, goal, noise and the plan every iteration starts
/// from (so that each one does the same work), with one obstacle on the way to the goal.
struct Bench<D, const NX: usize, const NU: usize> {
    name: &'static str,
    dynamics: D,
    cost: TrackingCost<f32, NX, NU, 4>,
    x0: [f32; NX],
    sigma: [f32; NU],
    start_plan: [f32; NU],
}

fn unicycle() -> Bench<Unicycle, 3, 2> {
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
    Bench {
        name: "unicycle",
        dynamics: Unicycle,
        cost,
        x0: [0.0; 3],
        sigma: [0.8, 0.8],
        start_plan: [0.5, 0.0],
    }
}

fn dubins() -> Bench<Dubins, 4, 2> {
    let mut cost = TrackingCost::new(
        [0.8, 0.8, 0.0, 0.1],
        [10.0, 10.0, 0.0, 1.0],
        [0.05, 0.1],
        [3.0, 0.0, 0.0, 0.0],
    );
    cost.agent_radius = 0.1;
    cost.add_obstacle(Obstacle::Circle {
        center: [1.5, 0.0],
        radius: 0.4,
    })
    .expect("capacity 4");
    Bench {
        name: "dubins",
        dynamics: Dubins,
        cost,
        x0: [0.0, 0.0, 0.0, 0.5],
        sigma: [0.8, 1.0],
        start_plan: [0.0, 0.0],
    }
}

fn quadcopter() -> Bench<Quadcopter<f32>, 12, 4> {
    let quad = Quadcopter::default();
    let mut goal = [0.0f32; 12];
    goal[0] = 3.0;
    goal[2] = 1.0;
    let mut cost = TrackingCost::new(
        [1.0, 1.0, 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0],
        [
            10.0, 10.0, 10.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ],
        [0.01, 0.1, 0.1, 0.1],
        goal,
    );
    cost.u_ref = quad.rest_control();
    cost.agent_radius = 0.2;
    cost.add_obstacle(Obstacle::Cylinder {
        center: [1.5, 0.0],
        radius: 0.4,
        z_min: 0.0,
        z_max: 2.0,
    })
    .expect("capacity 4");
    let mut x0 = [0.0f32; 12];
    x0[2] = 1.0;
    Bench {
        name: "quadcopter",
        dynamics: quad,
        cost,
        x0,
        sigma: [2.0, 0.5, 0.5, 0.5],
        start_plan: quad.rest_control(),
    }
}

impl<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize> Bench<D, NX, NU> {
    fn problem(&self) -> SingleAgent<'_, f32, D, NX, NU, 4> {
        SingleAgent {
            dynamics: &self.dynamics,
            cost: &self.cost,
            dt: DT,
            x0: self.x0,
        }
    }

    fn solver(&self, shape: Shape<f32>) -> Solver<f32, NU, 1, H, M> {
        let mut config = SsConfig::new(M, H, 1, self.sigma);
        config.shape = shape;
        Solver::new(config).expect("valid config")
    }

    /// Median of repeated timings of one MPPI iteration on `isa`, printed as a headline.
    fn headline(&self, isa: Isa, tag: &str) {
        let problem = self.problem();
        let mut s = self.solver(Shape::Mppi { eta: 10.0 });
        let reps = 20;
        let mut per_iteration = Vec::with_capacity(31);
        for round in 0..31u32 {
            let start = Instant::now();
            for r in 0..reps {
                let key = NoiseKey {
                    tick: round * reps + r,
                    ..NoiseKey::new(2)
                };
                s.reset(self.start_plan);
                black_box(solve(&mut s, isa, &problem, key));
            }
            per_iteration.push(start.elapsed().as_secs_f64() / reps as f64);
        }
        per_iteration.sort_by(|a, b| a.total_cmp(b));
        let median = per_iteration[per_iteration.len() / 2];
        println!(
            "ss-iteration {} f32 M={M} H={H}{tag}: {:.0} sample-steps/s (MPPI, {isa:?}, {LANES} lanes; median of 31 x {reps} iterations, {:.1} us per iteration)",
            self.name,
            (M * H) as f64 / median,
            median * 1e6
        );
    }

    fn criterion(&self, c: &mut Criterion) {
        let problem = self.problem();
        let mut group = c.benchmark_group(format!("ss-iteration {} f32 M={M} H={H}", self.name));
        group.throughput(criterion::Throughput::Elements((M * H) as u64));
        for (name, shape) in [
            ("mppi", Shape::Mppi { eta: 10.0 }),
            ("tsallis", Shape::tsallis_default()),
            ("cem", Shape::cem_default()),
        ] {
            let mut s = self.solver(shape);
            let mut tick = 0u32;
            group.bench_function(name, |b| {
                b.iter(|| {
                    tick = tick.wrapping_add(1);
                    let key = NoiseKey {
                        tick,
                        ..NoiseKey::new(1)
                    };
                    s.reset(self.start_plan);
                    black_box(solve(&mut s, Isa::best(), black_box(&problem), key))
                })
            });
        }
        group.finish();
    }
}

fn solve<R: Rollout<f32, NU, 1>, const NU: usize>(
    s: &mut Solver<f32, NU, 1, H, M>,
    isa: Isa,
    problem: &R,
    key: NoiseKey,
) -> dss_core::SsStatus<f32> {
    s.solve_on(isa, problem, key).expect("finite input")
}

fn bench(c: &mut Criterion) {
    unicycle().criterion(c);
    dubins().criterion(c);
    quadcopter().criterion(c);
}

criterion_group!(benches, bench);

fn main() {
    let best = Isa::best();
    unicycle().headline(best, "");
    dubins().headline(best, "");
    quadcopter().headline(best, "");
    for isa in Isa::ALL.into_iter().filter(|i| i.available() && *i != best) {
        unicycle().headline(isa, &format!(" [{isa:?}]"));
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
