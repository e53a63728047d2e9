//! Runs 20 stochastic-search iterations of the benchmark problem (M = 1024, H = 30, f32, one
//! obstacle on the way), for instruction-level profiling:
//! `valgrind --tool=callgrind target/release/examples/ss_profile [unicycle|dubins|quadcopter]
//! [mppi|tsallis|cem] [baseline|avx2|avx512]` (default: unicycle, mppi, the widest the CPU has).
//! Instructions per sample-step are callgrind's total over 20 x 1024 x 30 = 614,400.
use dss_core::{
    Dubins, Dynamics, Isa, NoiseKey, Obstacle, Quadcopter, Shape, SingleAgent, Solver, SsConfig,
    TrackingCost, Unicycle,
};

fn run<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    dynamics: D,
    cost: TrackingCost<f32, NX, NU, 4>,
    x0: [f32; NX],
    sigma: [f32; NU],
    plan: [f32; NU],
    shape: Shape<f32>,
    isa: Isa,
) -> f32 {
    let problem = SingleAgent {
        dynamics: &dynamics,
        cost: &cost,
        dt: 0.02,
        x0,
    };
    let mut config = SsConfig::new(1024, 30, 1, sigma);
    config.shape = shape;
    let mut solver = Solver::<f32, NU, 1, 30, 1024>::new(config).expect("valid");
    let mut best = 0.0;
    for tick in 0..20 {
        solver.reset(plan);
        let key = NoiseKey {
            tick,
            ..NoiseKey::new(1)
        };
        best += solver
            .solve_on(isa, &problem, key)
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
    let disc = Obstacle::Circle {
        center: [1.5, 0.0],
        radius: 0.4,
    };
    let best = match arg(1, "unicycle").as_str() {
        "dubins" => {
            let mut cost = TrackingCost::new(
                [0.8, 0.8, 0.0, 0.1],
                [10.0, 10.0, 0.0, 1.0],
                [0.05, 0.1],
                [3.0, 0.0, 0.0, 0.0],
            );
            cost.agent_radius = 0.1;
            cost.add_obstacle(disc).expect("capacity");
            let x0 = [0.0, 0.0, 0.0, 0.5];
            run(Dubins, cost, x0, [0.8, 1.0], [0.0; 2], shape, isa)
        }
        "quadcopter" => {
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
            let cylinder = Obstacle::Cylinder {
                center: [1.5, 0.0],
                radius: 0.4,
                z_min: 0.0,
                z_max: 2.0,
            };
            cost.add_obstacle(cylinder).expect("capacity");
            let mut x0 = [0.0f32; 12];
            x0[2] = 1.0;
            let hover = quad.rest_control();
            run(quad, cost, x0, [2.0, 0.5, 0.5, 0.5], hover, shape, isa)
        }
        _ => {
            let mut cost = TrackingCost::new(
                [0.8, 0.8, 0.0],
                [10.0, 10.0, 0.0],
                [0.1, 0.05],
                [3.0, 0.0, 0.0],
            );
            cost.agent_radius = 0.1;
            cost.add_obstacle(disc).expect("capacity");
            run(Unicycle, cost, [0.0; 3], [0.8, 0.8], [0.5, 0.0], shape, isa)
        }
    };
    println!("{best}");
}
