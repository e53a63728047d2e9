//! Every instruction set the CPU has computes the same bits as the baseline: the same plans and
//! the same status after two iterations, for each model and shape, with bounds and obstacles.
use dss_core::{
    ControlBounds, Dubins, Dynamics, Isa, NoiseKey, Obstacle, Quadcopter, Shape, SingleAgent,
    Solver, SsConfig, SsStatus, TrackingCost, Unicycle,
};

const M: usize = 200;
const H: usize = 12;

fn shapes() -> [Shape<f32>; 4] {
    [
        Shape::Mppi { eta: 2.0 },
        Shape::tsallis_default(),
        Shape::cem_default(),
        Shape::CemSoft {
            elite: 0.2,
            steepness: 10.0,
        },
    ]
}

/// Plans (as bits) and status of a few solves on `isa`.
fn solve_on<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    isa: Isa,
    dynamics: &D,
    cost: &TrackingCost<f32, NX, NU, 4>,
    x0: [f32; NX],
    sigma: [f32; NU],
) -> Vec<(Vec<u32>, SsStatus<f32>)> {
    let mut out = Vec::new();
    for shape in shapes() {
        let mut config = SsConfig::new(M, H, 2, sigma);
        config.shape = shape;
        config.bounds = Some(ControlBounds::symmetric(sigma.map(|s| 2.0 * s)));
        let mut solver = Solver::<f32, NU, 1, H, M>::new(config).expect("valid");
        solver.reset(dynamics.rest_control());
        for tick in 0..3 {
            let problem = SingleAgent {
                dynamics,
                cost,
                dt: 0.05,
                x0,
            };
            let key = NoiseKey {
                tick,
                ..NoiseKey::new(9)
            };
            let status = solver.solve_on(isa, &problem, key).expect("finite");
            let bits = solver.plan(0).iter().flatten().map(|v| v.to_bits());
            out.push((bits.collect(), status));
            solver.shift();
        }
    }
    out
}

fn every_isa_matches<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    dynamics: D,
    cost: TrackingCost<f32, NX, NU, 4>,
    x0: [f32; NX],
    sigma: [f32; NU],
) {
    let baseline = solve_on(Isa::Baseline, &dynamics, &cost, x0, sigma);
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        let results = solve_on(isa, &dynamics, &cost, x0, sigma);
        for (k, (a, b)) in baseline.iter().zip(results.iter()).enumerate() {
            assert_eq!(a.0, b.0, "{isa:?}: plan of solve {k}");
            assert_eq!(a.1.best_cost.to_bits(), b.1.best_cost.to_bits(), "{isa:?}");
            assert_eq!(a.1, b.1, "{isa:?}: status of solve {k}");
        }
    }
}

fn discs<const NX: usize, const NU: usize>(cost: &mut TrackingCost<f32, NX, NU, 4>) {
    cost.agent_radius = 0.1;
    for (c, r) in [([0.6, 0.05], 0.2), ([1.2, -0.3], 0.15), ([0.3, 0.6], 0.25)] {
        let disc = Obstacle::Circle {
            center: c,
            radius: r,
        };
        cost.add_obstacle(disc).expect("capacity");
    }
}

#[test]
fn unicycle_bits_on_every_isa() {
    let mut cost = TrackingCost::new([0.8, 0.8, 0.0], [10.0; 3], [0.1, 0.05], [2.0, 0.3, 0.0]);
    discs(&mut cost);
    every_isa_matches(Unicycle, cost, [0.0, 0.0, 0.3], [0.8, 0.8]);
}

#[test]
fn dubins_bits_on_every_isa() {
    let mut cost = TrackingCost::new(
        [0.8, 0.8, 0.0, 0.1],
        [10.0; 4],
        [0.05, 0.1],
        [2.0, 0.3, 0.0, 0.0],
    );
    discs(&mut cost);
    every_isa_matches(Dubins, cost, [0.0, 0.0, -0.2, 0.5], [0.8, 1.0]);
}

#[test]
fn quadcopter_bits_on_every_isa() {
    let quad = Quadcopter::default();
    let mut goal = [0.0f32; 12];
    goal[0] = 2.0;
    goal[2] = 1.0;
    let mut cost = TrackingCost::new([1.0; 12], [10.0; 12], [0.01, 0.1, 0.1, 0.1], goal);
    cost.u_ref = quad.rest_control();
    cost.agent_radius = 0.2;
    let cylinder = Obstacle::Cylinder {
        center: [1.0, 0.0],
        radius: 0.3,
        z_min: 0.0,
        z_max: 1.5,
    };
    cost.add_obstacle(cylinder).expect("capacity");
    let mut x0 = [0.0f32; 12];
    x0[2] = 1.0;
    every_isa_matches(quad, cost, x0, [2.0, 0.5, 0.5, 0.5]);
}
