//! What a run records over time, for the summary figure (`summary.png`/`.svg`), the planned
//! trajectories of the trajectory picture and the telemetry files (`timeseries.csv`,
//! `residuals.csv`, `dss run --jsonl`): none of it goes into `results.json`.

use dss_core::{Scalar, SolveError, SsStatus};

/// The swarm's ADMM residuals of one round of one tick, as sums of squares over the agents
/// that ran it (the swarm's residual is the square root: [`RoundResidual::norms`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RoundResidual {
    /// Primal residual, states: `sum over agents of |x - y|^2` (`dss_core::Residual::states`
    /// squared).
    pub primal_states_sq: f64,
    /// Primal residual, controls: `sum over agents of |u - z|^2`.
    pub primal_controls_sq: f64,
    /// Dual residual, states: `sum over agents of rho^2 |y_k - y_(k-1)|^2`, the change of each
    /// agent's global since the round before in the same tick (0 in round 0, which has none).
    pub dual_states_sq: f64,
    /// Dual residual, controls: `sum over agents of mu^2 |z_k - z_(k-1)|^2`.
    pub dual_controls_sq: f64,
}

impl RoundResidual {
    /// Adds `other`'s sums to these.
    pub fn add(&mut self, other: &RoundResidual) {
        self.primal_states_sq += other.primal_states_sq;
        self.primal_controls_sq += other.primal_controls_sq;
        self.dual_states_sq += other.dual_states_sq;
        self.dual_controls_sq += other.dual_controls_sq;
    }

    /// The swarm's residuals: primal states, primal controls, dual states, dual controls.
    pub fn norms(&self) -> [f64; 4] {
        [
            self.primal_states_sq.sqrt(),
            self.primal_controls_sq.sqrt(),
            self.dual_states_sq.sqrt(),
            self.dual_controls_sq.sqrt(),
        ]
    }
}

/// Every agent's planned trajectory at one tick, as it stood when the tick's control was read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// The tick.
    pub tick: u32,
    /// Per agent: the planned positions, from the state at the tick over the horizon (empty
    /// for an agent that was down).
    pub paths: Vec<Vec<[f64; 3]>>,
}

/// What stochastic search did for one agent in one tick: its local updates of the tick (one
/// per ADMM round; the centralised mode's one joint search).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickSs {
    /// Best sample cost of the tick's last solve that ran (`dss_core::SsStatus::best_cost`);
    /// `None` when no solve of the tick ran.
    pub best_cost: Option<f32>,
    /// Samples excluded for a non-finite cost, summed over the tick's solves.
    pub rejected_samples: u32,
    /// Iterations without a valid sample, summed over the tick's solves.
    pub skipped_iterations: u32,
}

impl TickSs {
    /// Counts one solve.
    pub fn add<S: Scalar>(&mut self, solve: &Result<SsStatus<S>, SolveError>) {
        if let Ok(s) = solve {
            self.best_cost = Some(s.best_cost.to_f64() as f32);
            self.rejected_samples += s.rejected_samples;
            self.skipped_iterations += s.skipped_iterations;
        }
    }
}

/// One agent over one step (tick `t` to `t + 1`): a row of `timeseries.csv`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AgentTick {
    /// Whether its controller ran in the tick (false while down after a fault).
    pub up: bool,
    /// Its state after the step (the robot model's components, SI units).
    pub state: Vec<f32>,
    /// The control applied in the step (the rest control while down).
    pub control: Vec<f32>,
    /// Stage cost of the step (`x_(t+1)`, `u_t`), the term of the trajectory cost.
    pub stage_cost: f32,
    /// Distance from its position after the step to its goal (m).
    pub goal_distance_m: f64,
    /// Distance from its position after the step to the nearest other agent's, centre to
    /// centre (m); `None` when it is alone.
    pub nearest_m: Option<f64>,
    /// Its solver in the tick; `None` while down, and for the firmware swarm.
    pub ss: Option<TickSs>,
}

/// A run over time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Per step (tick `t` to `t + 1`): the least centre-to-centre distance of any two agents
    /// over the step's motion (m); empty for one agent.
    pub min_distance_m: Vec<f64>,
    /// Per step: the agents within the goal tolerance after it.
    pub within_goal: Vec<u32>,
    /// Per step: the stage cost of the step, summed over the agents.
    pub stage_cost: Vec<f64>,
    /// Per step: the wall time since the step before (s; the first since the run's metrics
    /// started, so it includes building the agents). Not deterministic.
    pub tick_wall_s: Vec<f64>,
    /// Per tick, per ADMM round: the swarm's residuals (distributed thread swarm only; empty
    /// otherwise).
    pub residuals: Vec<Vec<RoundResidual>>,
    /// The planned trajectories at the ticks asked for (`dss run --plan-ticks`).
    pub plans: Vec<Plan>,
    /// Per step, per agent: the agent over the step.
    pub agents: Vec<Vec<AgentTick>>,
}

impl Series {
    /// Per ADMM round: the mean over the ticks of the swarm's residuals ([`RoundResidual::norms`]);
    /// empty without ADMM.
    pub fn mean_residuals(&self) -> Vec<[f64; 4]> {
        let rounds = self.residuals.iter().map(Vec::len).max().unwrap_or(0);
        (0..rounds)
            .map(|r| {
                let mut sum = [0.0; 4];
                let mut n = 0usize;
                for tick in self.residuals.iter().filter_map(|t| t.get(r)) {
                    for (s, v) in sum.iter_mut().zip(tick.norms()) {
                        *s += v;
                    }
                    n += 1;
                }
                sum.map(|s| s / n.max(1) as f64)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residual_norms_are_the_roots_of_the_summed_squares() {
        let mut r = RoundResidual {
            primal_states_sq: 9.0,
            primal_controls_sq: 1.0,
            dual_states_sq: 0.0,
            dual_controls_sq: 4.0,
        };
        r.add(&RoundResidual {
            primal_states_sq: 16.0,
            ..RoundResidual::default()
        });
        assert_eq!(r.norms(), [5.0, 1.0, 0.0, 2.0]);
    }

    #[test]
    fn mean_residuals_average_each_round_over_the_ticks() {
        let one = |x: f64| RoundResidual {
            primal_states_sq: x * x,
            ..RoundResidual::default()
        };
        let series = Series {
            residuals: vec![vec![one(1.0), one(4.0)], vec![one(3.0)]],
            ..Series::default()
        };
        let mean = series.mean_residuals();
        assert_eq!(mean.len(), 2);
        assert_eq!(mean[0][0], 2.0);
        assert_eq!(mean[1][0], 4.0);
        assert!(Series::default().mean_residuals().is_empty());
    }
}
