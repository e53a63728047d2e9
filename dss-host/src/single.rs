//! Single-agent MPC tasks: one robot drives to a goal past an obstacle that blocks the straight
//! line. They exercise the whole single-agent stack (dynamics, cost, shape functions, search,
//! warm start) and are the `dss run --single` job.
//!
//! Layouts (all in metres; the obstacle sits 5 cm off the start-goal line so that the line is
//! blocked but the problem is not perfectly symmetric):
//!
//! | system | start | goal | obstacle | agent radius | control bounds |
//! |---|---|---|---|---|---|
//! | unicycle | (0, 0), heading 0 | (3, 0) | disc at (1.5, 0.05), r = 0.4 | 0.1 | v in [-1.5, 1.5] m/s, w in [-3, 3] rad/s |
//! | Dubins car | (0, 0), heading 0, at rest | (3, 0), at rest | disc at (1.5, 0.05), r = 0.4 | 0.1 | w in [-3, 3] rad/s, a in [-3, 3] m/s^2 |
//! | quadcopter | (0, 0, 1), hovering | (3, 0, 1), hovering | cylinder at (1.5, 0.05), r = 0.4, z in [0, 3] | 0.1 | f in [0, 20] N, angular accelerations in [-10, 10] rad/s^2 |
//!
//! Weights, sampling std and `dt = 0.02` are the paper's (Sec. IV-A). Arrival means a
//! position error below [`GOAL_TOLERANCE`] at the end of the run; collisions are counted
//! continuously on the executed trajectory (every step's swept segment against every obstacle,
//! with the agent radius), by the same test the cost uses.

use dss_core::{
    ControlBounds, Dubins, Dynamics, Mpc, NoiseKey, Obstacle, Quadcopter, Scalar, Shape,
    ShapeParams, SsConfig, TrackingCost, Unicycle,
};

/// Position error (m) under which the robot counts as arrived.
pub const GOAL_TOLERANCE: f64 = 0.1;
/// Obstacle capacity of the single-agent tasks.
pub const MAX_OBSTACLES: usize = 4;
/// Horizon capacity (the paper's T_MPC).
pub const HORIZON: usize = 30;
/// Sample capacity.
pub const MAX_SAMPLES: usize = 1024;

pub use dss_core::{ShapeKind, System};

/// The shape with the parameters used for `system`. MPPI's temperature follows the cost scale
/// of each system (the quadcopter's weights are 1000 times the unicycle's).
pub fn shape_for<S: Scalar>(system: System, kind: ShapeKind) -> Shape<S> {
    let eta = match system {
        System::Unicycle => 2.0,
        System::Dubins => 10.0,
        System::Quadcopter => 5000.0,
    };
    Shape::new(kind, &ShapeParams::with_eta(S::from_f64(eta)))
}

/// Run settings of a single-agent task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingleSettings {
    /// Samples per SS iteration (at most [`MAX_SAMPLES`]).
    pub samples: usize,
    /// SS iterations per control tick.
    pub iterations: usize,
    /// Control ticks (each `dt = 0.02` s).
    pub steps: usize,
    /// Noise seed.
    pub seed: u64,
}

impl Default for SingleSettings {
    fn default() -> Self {
        Self {
            samples: 256,
            iterations: 3,
            steps: 300,
            seed: 1,
        }
    }
}

/// Outcome of a single-agent run.
#[derive(Clone, Debug, PartialEq)]
pub struct SingleOutcome {
    /// Executed positions, one per tick plus the start.
    pub positions: Vec<[f64; 3]>,
    /// Final position error in metres.
    pub final_error: f64,
    /// First tick at which the position error fell below [`GOAL_TOLERANCE`].
    pub arrived_at: Option<usize>,
    /// Collisions on the executed trajectory (steps whose swept segment touched an obstacle).
    pub collisions: u32,
    /// Samples rejected for non-finite costs over the run.
    pub rejected_samples: u32,
}

impl SingleOutcome {
    /// Arrived (final error within tolerance) without a collision.
    pub fn success(&self) -> bool {
        self.final_error < GOAL_TOLERANCE && self.collisions == 0
    }
}

const DT: f64 = 0.02;
const OBSTACLE_CENTER: [f64; 2] = [1.5, 0.05];
const OBSTACLE_RADIUS: f64 = 0.4;
const AGENT_RADIUS: f64 = 0.1;

fn s<S: Scalar>(v: f64) -> S {
    S::from_f64(v)
}

fn arr<S: Scalar, const N: usize>(v: [f64; N]) -> [S; N] {
    v.map(S::from_f64)
}

/// The quadcopter's paper weights and goal, `(q, qf, goal)`: `qf = 100 q`, the goal 3 m along
/// `x` at 1 m height.
pub fn quadcopter_paper_weights() -> ([f64; 12], [f64; 12], [f64; 12]) {
    let q = [
        1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0, 1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0,
    ];
    let mut goal = [0.0; 12];
    goal[0] = 3.0;
    goal[2] = 1.0;
    (q, q.map(|w| 100.0 * w), goal)
}

/// Runs `system` with shape `kind` in number type `S`.
pub fn run_single<S: Scalar>(
    system: System,
    kind: ShapeKind,
    settings: &SingleSettings,
) -> SingleOutcome {
    let circle = Obstacle::Circle {
        center: arr(OBSTACLE_CENTER),
        radius: s(OBSTACLE_RADIUS),
    };
    let shape = shape_for::<S>(system, kind);
    match system {
        System::Unicycle => {
            let mut cost = TrackingCost::new(
                arr([0.8, 0.8, 0.0]),
                arr([10.0, 10.0, 0.0]),
                arr([0.1, 0.05]),
                arr([3.0, 0.0, 0.0]),
            );
            let bounds = ControlBounds::symmetric(arr([1.5, 3.0]));
            closed_loop(
                Unicycle,
                &mut cost,
                circle,
                [0.8, 0.8],
                bounds,
                shape,
                [0.0; 3],
                settings,
            )
        }
        System::Dubins => {
            let mut cost = TrackingCost::new(
                arr([6.0, 6.0, 0.0, 1.0]),
                arr([6.0, 6.0, 0.0, 1.0]),
                arr([0.1, 0.05]),
                arr([3.0, 0.0, 0.0, 0.0]),
            );
            let bounds = ControlBounds::symmetric(arr([3.0, 3.0]));
            closed_loop(
                Dubins,
                &mut cost,
                circle,
                [0.8, 0.8],
                bounds,
                shape,
                [0.0; 4],
                settings,
            )
        }
        System::Quadcopter => {
            let quad = Quadcopter::<S>::default();
            let (q, qf, goal) = quadcopter_paper_weights();
            let mut cost = TrackingCost::new(arr(q), arr(qf), arr([1.0; 4]), arr(goal));
            cost.u_ref = quad.rest_control();
            let bounds = ControlBounds {
                lower: arr([0.0, -10.0, -10.0, -10.0]),
                upper: arr([20.0, 10.0, 10.0, 10.0]),
            };
            let cylinder = Obstacle::Cylinder {
                center: arr(OBSTACLE_CENTER),
                radius: s(OBSTACLE_RADIUS),
                z_min: s(0.0),
                z_max: s(3.0),
            };
            let mut start = [0.0; 12];
            start[2] = 1.0;
            closed_loop(
                quad,
                &mut cost,
                cylinder,
                [2.0, 1.0, 1.0, 1.0],
                bounds,
                shape,
                start,
                settings,
            )
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn closed_loop<S, D, const NX: usize, const NU: usize>(
    dynamics: D,
    cost: &mut TrackingCost<S, NX, NU, MAX_OBSTACLES>,
    obstacle: Obstacle<S>,
    sigma: [f64; NU],
    bounds: ControlBounds<S, NU>,
    shape: Shape<S>,
    start: [f64; NX],
    settings: &SingleSettings,
) -> SingleOutcome
where
    S: Scalar,
    D: Dynamics<S, NX, NU> + Clone,
{
    cost.agent_radius = s(AGENT_RADIUS);
    cost.add_obstacle(obstacle).expect("one obstacle fits");
    let goal = dynamics.position(&cost.x_ref).map(|v| v.to_f64());
    let mut config = SsConfig::new(settings.samples, HORIZON, settings.iterations, arr(sigma));
    config.shape = shape;
    config.bounds = Some(bounds);
    let mut mpc = Mpc::<S, D, NX, NU, MAX_OBSTACLES, HORIZON, MAX_SAMPLES>::new(
        dynamics.clone(),
        cost.clone(),
        s(DT),
        config,
    )
    .expect("the task's configuration is valid");
    let mut x: [S; NX] = arr(start);
    let to_f64 = |p: [S; 3]| p.map(|v| v.to_f64());
    let mut positions = vec![to_f64(dynamics.position(&x))];
    let mut collisions = 0;
    let mut rejected = 0;
    let mut arrived_at = None;
    for tick in 0..settings.steps {
        let key = NoiseKey {
            tick: tick as u32,
            ..NoiseKey::new(settings.seed)
        };
        let solution = mpc.tick(&x, key).expect("the measured state is finite");
        rejected += solution.status.rejected_samples;
        let next = dynamics.step(&x, &solution.control, s(DT));
        collisions += cost.obstacle_hits(&dynamics.position(&x), &dynamics.position(&next));
        x = next;
        let p = to_f64(dynamics.position(&x));
        positions.push(p);
        if arrived_at.is_none() && distance(&p, &goal) < GOAL_TOLERANCE {
            arrived_at = Some(tick + 1);
        }
    }
    let last = positions.last().copied().unwrap_or_default();
    SingleOutcome {
        final_error: distance(&last, &goal),
        positions,
        arrived_at,
        collisions,
        rejected_samples: rejected,
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}
