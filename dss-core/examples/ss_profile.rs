//! Runs 20 stochastic-search iterations of the benchmark problem, for instruction-level
//! profiling (`valgrind --tool=callgrind target/release/examples/ss_profile`).
use dss_core::{NoiseKey, Obstacle, Shape, SingleAgent, Solver, SsConfig, TrackingCost, Unicycle};

fn main() {
    let mut cost = TrackingCost::<f32, 3, 2, 4>::new(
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
    .expect("capacity");
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: 0.02,
        x0: [0.0, 0.0, 0.0],
    };
    let mut config = SsConfig::new(1024, 30, 1, [0.8, 0.8]);
    config.shape = Shape::Mppi { eta: 10.0 };
    let mut solver = Solver::<f32, 2, 1, 30, 1024>::new(config).expect("valid");
    let mut best = 0.0;
    for tick in 0..20 {
        solver.reset([0.5, 0.0]);
        best += solver
            .solve(
                &problem,
                NoiseKey {
                    tick,
                    ..NoiseKey::new(1)
                },
            )
            .expect("finite")
            .best_cost;
    }
    println!("{best}");
}
