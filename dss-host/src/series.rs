//! What a run records over time, for the summary figure (`summary.png`/`.svg`) and the planned
//! trajectories of the trajectory picture: none of it goes into `results.json`.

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
