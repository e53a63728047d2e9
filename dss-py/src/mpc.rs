//! `dss._dss.Mpc`: single-agent MPC of a built-in robot model in f64, the core's `Mpc` behind a
//! Python class. The package's `dss.Mpc` fills in the per-model defaults (the paper's weights,
//! sampling spread and control bounds) and calls this with every setting spelled out.

use dss_core::{
    ControlBounds, Dubins, Dynamics, Mpc as CoreMpc, NoiseKey, Obstacle, Quadcopter, Shape,
    ShapeKind, ShapeParams, SsConfig, System, TrackingCost, Unicycle,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Horizon capacity (steps).
const H: usize = 60;
/// Sample capacity.
const M: usize = 4096;
/// Obstacle capacity.
const NO: usize = 16;

type Core<D, const NX: usize, const NU: usize> = Box<CoreMpc<f64, D, NX, NU, NO, H, M>>;

/// One controller per model.
enum Model {
    Unicycle(Core<Unicycle, 3, 2>),
    Dubins(Core<Dubins, 4, 2>),
    Quadcopter(Core<Quadcopter<f64>, 12, 4>),
}

/// Every setting of a controller, as the package passes them.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub struct Settings {
    system: String,
    q: Vec<f64>,
    qf: Vec<f64>,
    r: Vec<f64>,
    goal: Vec<f64>,
    /// `None`: the model's rest control.
    u_ref: Option<Vec<f64>>,
    sigma: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// `(x, y, radius)` discs, or `(x, y, radius, z_min, z_max)` cylinders.
    obstacles: Vec<Vec<f64>>,
    agent_radius: f64,
    dt: f64,
    horizon: usize,
    samples: usize,
    iterations: usize,
    optimizer: String,
    eta: f64,
    seed: u64,
}

/// Single-agent MPC of a built-in model (see the package's `dss.Mpc`).
#[pyclass(module = "dss._dss")]
pub struct Mpc {
    model: Model,
    seed: u64,
    tick: u32,
    settings: Settings,
}

fn bad(what: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(what.to_string())
}

/// `v` as an array of `N`, or an error naming `field`.
fn array<const N: usize>(field: &str, v: &[f64]) -> PyResult<[f64; N]> {
    v.try_into()
        .map_err(|_| bad(format!("{field}: {} values, expected {N}", v.len())))
}

fn obstacle(o: &[f64]) -> PyResult<Obstacle<f64>> {
    match *o {
        [x, y, radius] => Ok(Obstacle::Circle {
            center: [x, y],
            radius,
        }),
        [x, y, radius, z_min, z_max] => Ok(Obstacle::Cylinder {
            center: [x, y],
            radius,
            z_min,
            z_max,
        }),
        _ => Err(bad(format!(
            "obstacle {o:?}: expected (x, y, radius) or (x, y, radius, z_min, z_max)"
        ))),
    }
}

/// The controller of `dynamics` with `s`'s settings.
fn build<D: Dynamics<f64, NX, NU>, const NX: usize, const NU: usize>(
    dynamics: D,
    s: &Settings,
) -> PyResult<Core<D, NX, NU>> {
    let mut cost = TrackingCost::<f64, NX, NU, NO>::new(
        array("q", &s.q)?,
        array("qf", &s.qf)?,
        array("r", &s.r)?,
        array("goal", &s.goal)?,
    );
    cost.u_ref = match &s.u_ref {
        Some(u) => array("u_ref", u)?,
        None => dynamics.rest_control(),
    };
    cost.agent_radius = s.agent_radius;
    for o in &s.obstacles {
        cost.add_obstacle(obstacle(o)?)
            .map_err(|_| bad(format!("obstacles: at most {NO}")))?;
    }
    if s.horizon > H || s.samples > M {
        return Err(bad(format!(
            "horizon {} and samples {}: at most {H} and {M}",
            s.horizon, s.samples
        )));
    }
    let kind: ShapeKind = s.optimizer.parse().map_err(bad)?;
    let mut config = SsConfig::new(
        s.samples,
        s.horizon,
        s.iterations,
        array("sigma", &s.sigma)?,
    );
    config.shape = Shape::new(kind, &ShapeParams::with_eta(s.eta));
    config.bounds = Some(ControlBounds {
        lower: array("lower", &s.lower)?,
        upper: array("upper", &s.upper)?,
    });
    let mpc = CoreMpc::new(dynamics, cost, s.dt, config).map_err(bad)?;
    Ok(Box::new(mpc))
}

fn model(s: &Settings) -> PyResult<Model> {
    let system: System = s.system.parse().map_err(bad)?;
    Ok(match system {
        System::Unicycle => Model::Unicycle(build(Unicycle, s)?),
        System::Dubins => Model::Dubins(build(Dubins, s)?),
        System::Quadcopter => Model::Quadcopter(build(Quadcopter::default(), s)?),
    })
}

/// One tick of `mpc` from `state`: the control to apply.
fn tick<D: Dynamics<f64, NX, NU>, const NX: usize, const NU: usize>(
    mpc: &mut CoreMpc<f64, D, NX, NU, NO, H, M>,
    state: &[f64],
    key: NoiseKey,
) -> PyResult<Vec<f64>> {
    let x = array::<NX>("state", state)?;
    let solution = mpc.tick(&x, key).map_err(bad)?;
    Ok(solution.control.to_vec())
}

#[pymethods]
impl Mpc {
    /// A controller with every setting given (the package's `dss.Mpc` fills the defaults).
    #[new]
    fn new(settings: Settings) -> PyResult<Self> {
        Ok(Mpc {
            model: model(&settings)?,
            seed: settings.seed,
            tick: 0,
            settings,
        })
    }

    /// Plans from the measured `state` and returns the control to apply now; the plan shifts
    /// for the next call. Each call is one control tick (its own noise).
    fn step(&mut self, state: Vec<f64>) -> PyResult<Vec<f64>> {
        let key = NoiseKey {
            tick: self.tick,
            ..NoiseKey::new(self.seed)
        };
        let control = match &mut self.model {
            Model::Unicycle(m) => tick(m, &state, key),
            Model::Dubins(m) => tick(m, &state, key),
            Model::Quadcopter(m) => tick(m, &state, key),
        }?;
        self.tick = self.tick.wrapping_add(1);
        Ok(control)
    }

    /// The current plan: the controls of the horizon, from the next tick on.
    fn plan(&self) -> Vec<Vec<f64>> {
        match &self.model {
            Model::Unicycle(m) => m.plan().iter().map(|u| u.to_vec()).collect(),
            Model::Dubins(m) => m.plan().iter().map(|u| u.to_vec()).collect(),
            Model::Quadcopter(m) => m.plan().iter().map(|u| u.to_vec()).collect(),
        }
    }

    /// Forgets the plan and the tick count: the controller as just built.
    fn reset(&mut self) -> PyResult<()> {
        self.model = model(&self.settings)?;
        self.tick = 0;
        Ok(())
    }

    /// Moves the goal (a full state); the rest of the cost is unchanged.
    fn set_goal(&mut self, goal: Vec<f64>) -> PyResult<()> {
        match &mut self.model {
            Model::Unicycle(m) => m.set_goal(array("goal", &goal)?),
            Model::Dubins(m) => m.set_goal(array("goal", &goal)?),
            Model::Quadcopter(m) => m.set_goal(array("goal", &goal)?),
        }
        .map_err(bad)?;
        self.settings.goal = goal;
        Ok(())
    }

    /// The control ticks run since it was built or reset.
    #[getter]
    fn ticks(&self) -> u32 {
        self.tick
    }
}
