//! The benchmark problems: per model, one robot driving to a goal 3 m ahead with one obstacle
//! on the way, searched with M = 1024 samples over H = 30 steps of 0.02 s; and the model
//! builders they share with the instruction-set test's problems. Included with `#[path]` by
//! benches/ss.rs, benches/fixed.rs, examples/ss_profile.rs and tests/isa.rs, each of which uses
//! a part of it.
#![allow(dead_code)]

use dss_core::{
    Dubins, Dynamics, Obstacle, Quadcopter, Scalar, Shape, SingleAgent, Solver, SsConfig,
    TrackingCost, Unicycle,
};

/// Samples of the benchmark problems (the paper's M).
pub const M: usize = 1024;
/// Horizon of the benchmark problems (the paper's T_MPC).
pub const H: usize = 30;
/// Time step of the benchmark problems in seconds.
pub const DT: f64 = 0.02;
/// Obstacle capacity of every problem here.
pub const NO: usize = 4;

/// One robot's search problem: the model, its cost with goal and obstacles, the start state,
/// the sampling noise and the plan every measured iteration starts from (so that each one does
/// the same work).
pub struct Problem<S, D, const NX: usize, const NU: usize> {
    /// Model name, as the bench lines print it.
    pub name: &'static str,
    pub dynamics: D,
    pub cost: TrackingCost<S, NX, NU, NO>,
    pub x0: [S; NX],
    pub sigma: [S; NU],
    pub start_plan: [S; NU],
}

fn arr<S: Scalar, const N: usize>(v: [f64; N]) -> [S; N] {
    v.map(S::from_f64)
}

fn obstacle<S: Scalar>(o: &Obstacle<f64>) -> Obstacle<S> {
    match *o {
        Obstacle::Circle { center, radius } => Obstacle::Circle {
            center: arr(center),
            radius: S::from_f64(radius),
        },
        Obstacle::Cylinder {
            center,
            radius,
            z_min,
            z_max,
        } => Obstacle::Cylinder {
            center: arr(center),
            radius: S::from_f64(radius),
            z_min: S::from_f64(z_min),
            z_max: S::from_f64(z_max),
        },
    }
}

impl<S: Scalar, D: Dynamics<S, NX, NU>, const NX: usize, const NU: usize> Problem<S, D, NX, NU> {
    /// `dynamics` from `x0` to the goal `x_ref` with the weights `q`, `qf`, `r`, sampling noise
    /// `sigma`, the reference control and the start plan at the model's rest control, a robot of
    /// radius `agent_radius` and no obstacles.
    fn build(
        name: &'static str,
        dynamics: D,
        [q, qf, x_ref, x0]: [[f64; NX]; 4],
        [r, sigma]: [[f64; NU]; 2],
        agent_radius: f64,
    ) -> Self {
        let mut cost = TrackingCost::new(arr(q), arr(qf), arr(r), arr(x_ref));
        cost.u_ref = dynamics.rest_control();
        cost.agent_radius = S::from_f64(agent_radius);
        Problem {
            name,
            start_plan: dynamics.rest_control(),
            dynamics,
            cost,
            x0: arr(x0),
            sigma: arr(sigma),
        }
    }

    /// The problem with `obstacles` added.
    pub fn around(mut self, obstacles: &[Obstacle<f64>]) -> Self {
        for o in obstacles {
            self.cost.add_obstacle(obstacle(o)).expect("capacity 4");
        }
        self
    }

    /// The problem as a rollout with time step `dt`.
    pub fn rollout(&self, dt: S) -> SingleAgent<'_, S, D, NX, NU, NO> {
        SingleAgent {
            dynamics: &self.dynamics,
            cost: &self.cost,
            dt,
            x0: self.x0,
        }
    }

    /// A solver of the benchmark size, one iteration per solve, with shape `shape`.
    pub fn solver(&self, shape: Shape<S>) -> Solver<S, NU, 1, H, M> {
        let mut config = SsConfig::new(M, H, 1, self.sigma);
        config.shape = shape;
        Solver::new(config).expect("valid config")
    }
}

impl<S: Scalar> Problem<S, Unicycle, 3, 2> {
    /// The unicycle (radius 0.1 m, Q = (0.8, 0.8, 0), R = (0.1, 0.05), sigma = (0.8, 0.8)) from
    /// `x0` to `goal` with terminal weights `qf`.
    pub fn unicycle(qf: [f64; 3], goal: [f64; 3], x0: [f64; 3]) -> Self {
        let q = [0.8, 0.8, 0.0];
        let noise = [[0.1, 0.05], [0.8, 0.8]];
        Self::build("unicycle", Unicycle, [q, qf, goal, x0], noise, 0.1)
    }
}

impl<S: Scalar> Problem<S, Dubins, 4, 2> {
    /// The Dubins car (radius 0.1 m, Q = (0.8, 0.8, 0, 0.1), R = (0.05, 0.1),
    /// sigma = (0.8, 1.0)) from `x0` to `goal` with terminal weights `qf`.
    pub fn dubins(qf: [f64; 4], goal: [f64; 4], x0: [f64; 4]) -> Self {
        let q = [0.8, 0.8, 0.0, 0.1];
        let noise = [[0.05, 0.1], [0.8, 1.0]];
        Self::build("dubins", Dubins, [q, qf, goal, x0], noise, 0.1)
    }
}

impl<S: Scalar> Problem<S, Quadcopter<S>, 12, 4> {
    /// The quadcopter (radius 0.2 m, R = (0.01, 0.1, 0.1, 0.1), sigma = (2, 0.5, 0.5, 0.5),
    /// reference control and start plan the hover thrust) hovering at 1 m over the origin, to
    /// hover at `goal` (x, y, z) with weights `q` and `qf`.
    pub fn quadcopter(q: [f64; 12], qf: [f64; 12], goal: [f64; 3]) -> Self {
        let at = |p: [f64; 3]| {
            let mut x = [0.0; 12];
            x[..3].copy_from_slice(&p);
            x
        };
        let states = [q, qf, at(goal), at([0.0, 0.0, 1.0])];
        let noise = [[0.01, 0.1, 0.1, 0.1], [2.0, 0.5, 0.5, 0.5]];
        Self::build("quadcopter", Quadcopter::default(), states, noise, 0.2)
    }
}

/// A disc at `center` with radius `radius`.
pub const fn disc(center: [f64; 2], radius: f64) -> Obstacle<f64> {
    Obstacle::Circle { center, radius }
}

/// A vertical cylinder at `center` with radius `radius` from `z_min` to `z_max`.
pub const fn cylinder(center: [f64; 2], radius: f64, [z_min, z_max]: [f64; 2]) -> Obstacle<f64> {
    Obstacle::Cylinder {
        center,
        radius,
        z_min,
        z_max,
    }
}

/// The obstacle on the way of the planar benchmark robots.
const DISC: Obstacle<f64> = disc([1.5, 0.0], 0.4);

/// The unicycle benchmark, from the origin to (3, 0), starting from straight ahead at 0.5 m/s.
pub fn unicycle<S: Scalar>() -> Problem<S, Unicycle, 3, 2> {
    let mut p = Problem::unicycle([10.0, 10.0, 0.0], [3.0, 0.0, 0.0], [0.0; 3]).around(&[DISC]);
    p.start_plan = arr([0.5, 0.0]);
    p
}

/// The Dubins benchmark, from the origin at 0.5 m/s to rest at (3, 0).
pub fn dubins<S: Scalar>() -> Problem<S, Dubins, 4, 2> {
    let goal = [3.0, 0.0, 0.0, 0.0];
    Problem::dubins([10.0, 10.0, 0.0, 1.0], goal, [0.0, 0.0, 0.0, 0.5]).around(&[DISC])
}

/// The quadcopter benchmark, from hover at (0, 0, 1) to hover at (3, 0, 1) past a cylinder.
pub fn quadcopter<S: Scalar>() -> Problem<S, Quadcopter<S>, 12, 4> {
    let q = [1.0, 1.0, 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0];
    let qf = [
        10.0, 10.0, 10.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ];
    let obstacle = cylinder([1.5, 0.0], 0.4, [0.0, 2.0]);
    Problem::quadcopter(q, qf, [3.0, 0.0, 1.0]).around(&[obstacle])
}
