//! Single-agent MPC: one robot, a tracking cost with obstacles, stochastic search each tick.

use crate::cost::TrackingCost;
use crate::dynamics::Dynamics;
use crate::error::{require_positive, ConfigError, SolveError};
use crate::noise::NoiseKey;
use crate::scalar::Scalar;
use crate::ss::{LaneScores, Rollout, Solver, SsConfig, SsStatus, LANES};

/// One agent's rollout: dynamics, cost and time step from a given initial state.
#[derive(Clone, Copy, Debug)]
pub struct SingleAgent<'a, S, D, const NX: usize, const NU: usize, const NO: usize> {
    /// Robot model.
    pub dynamics: &'a D,
    /// Tracking cost and obstacles.
    pub cost: &'a TrackingCost<S, NX, NU, NO>,
    /// Time step in seconds.
    pub dt: S,
    /// Measured state the rollouts start from.
    pub x0: [S; NX],
}

impl<S, D, const NX: usize, const NU: usize, const NO: usize> Rollout<S, NU, 1>
    for SingleAgent<'_, S, D, NX, NU, NO>
where
    S: Scalar,
    D: Dynamics<S, NX, NU>,
{
    type State = [[S; LANES]; NX];

    fn check_input(&self) -> Result<(), SolveError> {
        if self.x0.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(SolveError::NonFiniteInput)
        }
    }

    #[inline]
    fn initial(&self) -> Self::State {
        self.x0.map(|v| [v; LANES])
    }

    #[inline(always)]
    fn step(
        &self,
        _t: usize,
        x: &mut Self::State,
        u: &[[[S; LANES]; NU]; 1],
        scores: &mut LaneScores<S>,
    ) {
        let before = self.dynamics.position_lanes(x);
        self.dynamics.step_lanes(x, &u[0], self.dt);
        scores.add_costs(&self.cost.stage_lanes(x, &u[0]));
        if !self.cost.obstacles().is_empty() {
            let after = self.dynamics.position_lanes(x);
            self.cost
                .add_obstacle_hits_lanes(&before, &after, &mut scores.collisions);
        }
    }

    #[inline]
    fn terminal(&self, x: &Self::State, scores: &mut LaneScores<S>) {
        scores.add_costs(&self.cost.terminal_lanes(x));
    }
}

/// The result of one MPC tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution<S, const NU: usize> {
    /// The control to apply now.
    pub control: [S; NU],
    /// How the search went.
    pub status: SsStatus<S>,
}

/// Receding-horizon controller for one agent (`NO` obstacles, horizon `H`, `M` samples).
#[derive(Clone, Debug)]
pub struct Mpc<
    S,
    D,
    const NX: usize,
    const NU: usize,
    const NO: usize,
    const H: usize,
    const M: usize,
> {
    dynamics: D,
    cost: TrackingCost<S, NX, NU, NO>,
    dt: S,
    solver: Solver<S, NU, 1, H, M>,
}

impl<S, D, const NX: usize, const NU: usize, const NO: usize, const H: usize, const M: usize>
    Mpc<S, D, NX, NU, NO, H, M>
where
    S: Scalar,
    D: Dynamics<S, NX, NU>,
{
    /// Validates everything and starts from the robot's rest control.
    pub fn new(
        dynamics: D,
        cost: TrackingCost<S, NX, NU, NO>,
        dt: S,
        config: SsConfig<S, NU>,
    ) -> Result<Self, ConfigError> {
        require_positive("dt", dt)?;
        cost.validate()?;
        let solver = Solver::at_rest(config, dynamics.rest_control())?;
        Ok(Self {
            dynamics,
            cost,
            dt,
            solver,
        })
    }

    /// Plans from the measured state `x`, returns the control to apply and shifts the plan for
    /// the next tick.
    pub fn tick(&mut self, x: &[S; NX], key: NoiseKey) -> Result<Solution<S, NU>, SolveError> {
        let problem = SingleAgent {
            dynamics: &self.dynamics,
            cost: &self.cost,
            dt: self.dt,
            x0: *x,
        };
        let status = self.solver.solve(&problem, key)?;
        let control = self.solver.first_control(0);
        self.solver.shift();
        Ok(Solution { control, status })
    }

    /// The current plan (after the last tick's shift).
    pub fn plan(&self) -> &[[S; NU]] {
        self.solver.plan(0)
    }

    /// The robot model.
    pub fn dynamics(&self) -> &D {
        &self.dynamics
    }

    /// The cost.
    pub fn cost(&self) -> &TrackingCost<S, NX, NU, NO> {
        &self.cost
    }

    /// Time step in seconds.
    pub fn dt(&self) -> S {
        self.dt
    }

    /// The solver (configuration and plan).
    pub fn solver(&self) -> &Solver<S, NU, 1, H, M> {
        &self.solver
    }

    /// Moves the goal; the rest of the cost is unchanged.
    pub fn set_goal(&mut self, x_ref: [S; NX]) -> Result<(), ConfigError> {
        if !x_ref.iter().all(|v| v.is_finite()) {
            return Err(ConfigError::NonFinite { field: "x_ref" });
        }
        self.cost.x_ref = x_ref;
        Ok(())
    }
}
