//! Distributed IPOPT: an ADMM round's local update (dss-core's [`LocalProblem`], the augmented
//! Lagrangian the agent's stochastic search would sample) solved by IPOPT, through dss-core's
//! [`LocalSolver`] hook.
//!
//! The program is the centralised one's ([`Program`]) in its local form ([`Goals::Local`]):
//! the own plan and one copy per neighbour as planned agents, the own plan with the paper's
//! cost, the discs, every copy and the predicted robots as constraints; every block with its
//! consensus term against its global. It starts from the agent's current plans (the warm start:
//! the previous round's, or the previous tick's shifted), and the baseline's rules hold as in
//! the centralised mode: each agent has `time_limit` seconds of solving per tick (over all its
//! rounds), and a solve that does not converge leaves the plans as they were.

use super::nlp::{Goals, Local, Predicted, Program, Settings, Tie};
use super::{run, IpoptCounters, Limits, Model, Outcome, Solve};
use dss_core::admm::{LocalProblem, LocalSolver};
use dss_core::{Dynamics, SolveError, SsStatus, Trajectory};

/// One agent's IPOPT local solver: the program's settings, its goal and the limits; what it
/// solved this tick and over the run.
#[derive(Clone, Debug)]
pub struct LocalIpopt<M, const NX: usize, const NU: usize> {
    model: M,
    settings: Settings<NX, NU>,
    limits: Limits,
    goal: [f64; NX],
    /// Solving time left this tick (`None`: no limit).
    left_s: Option<f64>,
    /// This tick's solves.
    tick: Vec<Solve>,
    /// The run's solves.
    counters: IpoptCounters,
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> LocalIpopt<M, NX, NU> {
    /// The solver of an agent going to `goal`.
    pub fn new(model: M, settings: Settings<NX, NU>, limits: Limits, goal: [f64; NX]) -> Self {
        LocalIpopt {
            model,
            settings,
            limits,
            goal,
            left_s: limits.time_limit,
            tick: Vec::new(),
            counters: IpoptCounters::default(),
        }
    }

    /// Starts a tick: its full time limit, no solves yet.
    pub fn begin_tick(&mut self) {
        self.left_s = self.limits.time_limit;
        self.tick.clear();
    }

    /// Ends a tick: counts its solves (a tick with one that did not converge is a tick not
    /// solved) and returns them.
    pub fn end_tick(&mut self) -> &[Solve] {
        self.counters.add_tick(&self.tick);
        &self.tick
    }

    /// The solves of the run so far.
    pub fn counters(&self) -> &IpoptCounters {
        &self.counters
    }

    /// The consensus side and the starting point of `problem` from `plans`, and what the own
    /// plan keeps clear of besides the discs and the copies.
    fn program_parts<D: Dynamics<f32, NX, NU>, const NO: usize, const B: usize, const H: usize>(
        &self,
        problem: &LocalProblem<'_, f32, D, NX, NU, NO, B, H>,
        plans: &[[[f32; NU]; H]],
    ) -> (Vec<[f64; NX]>, Local<NX, NU>, Vec<Predicted>, Vec<f64>) {
        let h = self.settings.horizon;
        let wide = |v: &[f32]| -> Vec<f64> { v.iter().map(|&v| v as f64).collect() };
        let mut x0 = Vec::new();
        let mut ties = Vec::new();
        for b in 0..problem.blocks() {
            let block = problem.block(b).expect("b < blocks");
            x0.push(block.x0.map(f64::from));
            ties.push(block.global.map(|g| Tie {
                y: (0..h).map(|t| g.x[t].map(f64::from)).collect(),
                z: (0..h).map(|t| g.u[t].map(f64::from)).collect(),
                lam: (0..h).map(|t| block.dual.x[t].map(f64::from)).collect(),
                xi: (0..h).map(|t| block.dual.u[t].map(f64::from)).collect(),
            }));
        }
        let config = problem.config();
        let local = Local {
            goal: self.goal,
            rho: config.rho as f64,
            mu: config.mu as f64,
            ties,
        };
        let radius = self.settings.agent_radius;
        let at = |p: [f32; 3]| Predicted {
            positions: vec![p.map(f64::from)],
            radius,
        };
        let along = |g: &Trajectory<f32, NX, NU, H>| Predicted {
            positions: (0..h)
                .map(|t| problem.dynamics().position(&g.x[t]).map(f64::from))
                .collect(),
            radius,
        };
        let mut predicted: Vec<Predicted> = problem.silent().iter().map(|p| at(*p)).collect();
        predicted.extend((1..problem.blocks()).filter_map(|b| problem.announced(b).map(along)));
        predicted.extend(problem.passing().iter().map(|(x, g)| match g {
            Some(g) => along(g),
            None => at(problem.dynamics().position(x)),
        }));
        let start = plans
            .iter()
            .flat_map(|p| wide(p[..h].as_flattened()))
            .collect();
        (x0, local, predicted, start)
    }
}

impl<M, const NX: usize, const NU: usize, const H: usize> LocalSolver<f32, NX, NU, H>
    for LocalIpopt<M, NX, NU>
where
    M: Model<NX, NU>,
{
    /// One IPOPT solve of the round's local problem from `plans`, into `plans` if it
    /// converged in the tick's time left; the status's `iterations` are IPOPT's.
    fn solve<D: Dynamics<f32, NX, NU>, const NO: usize, const B: usize>(
        &mut self,
        problem: &LocalProblem<'_, f32, D, NX, NU, NO, B, H>,
        plans: &mut [[[f32; NU]; H]],
    ) -> Result<SsStatus<f32>, SolveError> {
        assert_eq!(
            problem.horizon(),
            self.settings.horizon,
            "the agent plans the scenario's horizon"
        );
        let solve = match self.left_s {
            // Out of time this tick: the plans are held without a solve.
            Some(left) if left <= 0.0 => (
                Solve {
                    outcome: Outcome::TimeLimit,
                    iterations: 0,
                    wall_s: 0.0,
                },
                None,
            ),
            _ => {
                let (x0, local, predicted, start) = self.program_parts(problem, plans);
                let (model, settings) = (&self.model, &self.settings);
                run(&self.limits, self.left_s, |deadline| {
                    Program::new(
                        model,
                        settings,
                        &x0,
                        Goals::Local(&local),
                        &predicted,
                        &start,
                        deadline,
                    )
                })
            }
        };
        let (solve, solution) = solve;
        if let Some(left) = self.left_s.as_mut() {
            *left -= solve.wall_s;
        }
        if let Some(solution) = solution {
            let h = self.settings.horizon;
            for (b, plan) in plans.iter_mut().enumerate() {
                for (t, u) in plan[..h].iter_mut().enumerate() {
                    *u = core::array::from_fn(|j| solution[(b * h + t) * NU + j] as f32);
                }
            }
        }
        self.tick.push(solve);
        Ok(SsStatus {
            iterations: solve.iterations,
            ..SsStatus::default()
        })
    }
}
