//! The IPOPT baseline (feature `ipopt`, docs/ipopt.md): each MPC tick solved as a nonlinear
//! program by IPOPT instead of by stochastic search, as the paper's gradient-based comparison.
//!
//! The program ([`nlp::Program`]) is over the controls of the planned agents for the horizon:
//! the same explicit Euler rollout as dss-core's (its `Dynamics::step`, in `f64`), the same
//! quadratic cost (Q, Qf, R, `u_ref`), the control bounds as variable bounds, and collision
//! avoidance as smooth inequalities, the squared distance to every disc, to every other planned
//! agent and to every predicted robot at least `(r_i + r_j + margin)^2` after every step. First
//! derivatives are exact (forward-mode dual numbers through the core's step, [`dual`], and an
//! adjoint/sensitivity pass), the Hessian IPOPT's limited-memory approximation. Each tick starts
//! from the previous tick's solution shifted by one step.
//!
//! The baseline's rules: a solve that IPOPT does not finish (`Solve_Succeeded` or
//! `Solved_To_Acceptable_Level`) by the tick's wall-time limit, or that fails, leaves the plan
//! as it was (the previous plan, shifted): the agent holds it, and the tick is counted by
//! IPOPT's status ([`IpoptCounters`]).
//!
//! The centralised mode plans every agent in one program ([`Planner`]); the distributed mode
//! solves each agent's ADMM local update by IPOPT ([`LocalIpopt`], through dss-core's
//! `LocalSolver` hook), the same program in its local form ([`Goals::Local`]).

pub mod dual;
pub mod local;
pub mod model;
pub mod nlp;

pub use local::LocalIpopt;

pub use model::Model;
pub use nlp::{Disc, Goals, Local, Predicted, Settings, Tie, Weights};

use crate::scenario::Scenario;
use crate::swarm::arr64;
use ipopt::{Ipopt, SolveStatus};
use nlp::Program;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Held during every IPOPT solve: Debian's IPOPT factorises with the sequential MUMPS, whose
/// Fortran state is global, so two solves at once in one process corrupt each other (MUMPS
/// aborts with "Attempt to DEALLOCATE unallocated"). Solves run one at a time.
static SOLVING: Mutex<()> = Mutex::new(());

/// How IPOPT is run each tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Wall time per tick in seconds (`None`: none); past it the solve stops and the tick
    /// counts as `time_limit`.
    pub time_limit: Option<f64>,
    /// IPOPT iterations per tick (`max_iter`).
    pub max_iterations: u32,
    /// IPOPT's convergence tolerance (`tol`).
    pub tolerance: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            time_limit: None,
            max_iterations: 200,
            tolerance: 1e-6,
        }
    }
}

/// How one tick's solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// IPOPT converged (`Solve_Succeeded` or `Solved_To_Acceptable_Level`): the plan is its
    /// solution.
    Solved,
    /// The tick's wall-time limit passed first: the previous plan is held.
    TimeLimit,
    /// IPOPT ended with this status: the previous plan is held.
    Failed(SolveStatus),
}

/// One tick's solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solve {
    /// How it ended.
    pub outcome: Outcome,
    /// IPOPT iterations.
    pub iterations: u32,
    /// Its wall time in seconds (building the program included, waiting for another solve
    /// to finish not).
    pub wall_s: f64,
}

/// The IPOPT solves of a run (results.json `ipopt`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct IpoptCounters {
    /// Solves (one per tick and planner: per agent distributed, one joint centralised).
    pub solves: u64,
    /// Solves that converged.
    pub solved: u64,
    /// Solves stopped by the tick's wall-time limit (the row reads "time limit").
    pub time_limit: u64,
    /// Solves that failed otherwise, by IPOPT's status.
    pub failed: BTreeMap<String, u64>,
    /// Ticks with at least one solve that did not converge (time limit or failure).
    pub ticks_not_solved: u64,
    /// IPOPT iterations, summed.
    pub iterations: u64,
    /// The longest solve, in seconds.
    pub max_solve_s: f64,
    /// All solves' wall time, in seconds.
    pub total_solve_s: f64,
}

impl IpoptCounters {
    /// Counts one tick's solves.
    pub fn add_tick(&mut self, solves: &[Solve]) {
        let mut missed = false;
        for s in solves {
            self.solves += 1;
            self.iterations += s.iterations as u64;
            self.max_solve_s = self.max_solve_s.max(s.wall_s);
            self.total_solve_s += s.wall_s;
            match s.outcome {
                Outcome::Solved => self.solved += 1,
                Outcome::TimeLimit => self.time_limit += 1,
                Outcome::Failed(status) => {
                    *self.failed.entry(format!("{status:?}")).or_default() += 1
                }
            }
            missed |= s.outcome != Outcome::Solved;
        }
        self.ticks_not_solved += missed as u64;
    }

    /// Whether any solve hit the time limit: the run's row reads "time limit".
    pub fn hit_time_limit(&self) -> bool {
        self.time_limit > 0
    }
}

/// The run summary's line of `c`: "time limit" first when a solve hit it, as the paper's rows.
pub fn summary_line(c: &IpoptCounters) -> String {
    let failed: Vec<String> = c.failed.iter().map(|(s, n)| format!("{n} {s}")).collect();
    format!(
        "ipopt: {}{} solves, {} converged, {} stopped by the time limit, {} failed{}; {} iterations, longest solve {:.3} s",
        if c.hit_time_limit() { "time limit; " } else { "" },
        c.solves,
        c.solved,
        c.time_limit,
        c.failed.values().sum::<u64>(),
        if failed.is_empty() { String::new() } else { format!(" ({})", failed.join(", ")) },
        c.iterations,
        c.max_solve_s,
    )
}

/// The program settings of `scenario`: its horizon and planning step, the paper's cost weights,
/// control bounds, agent radius, safety margin and obstacles (a cylinder by its footprint: the
/// baseline keeps clear of it at every height, a smooth constraint where the height band is
/// not).
pub fn settings<const NX: usize, const NU: usize>(scenario: &Scenario) -> Settings<NX, NU> {
    Settings {
        horizon: scenario.horizon,
        dt: scenario.plan_dt(),
        weights: Weights {
            q: arr64(&scenario.q),
            qf: arr64(&scenario.qf),
            r: arr64(&scenario.r),
            u_ref: arr64(&scenario.u_ref),
        },
        bounds: dss_core::ControlBounds {
            lower: arr64(&scenario.lower),
            upper: arr64(&scenario.upper),
        },
        agent_radius: scenario.agent_radius,
        margin: scenario.safety_margin,
        discs: scenario
            .obstacles
            .iter()
            .map(|o| Disc {
                center: o.center,
                radius: o.radius,
            })
            .collect(),
    }
}

/// The per-tick limits of `scenario` (`[ipopt]`).
pub fn limits(scenario: &Scenario) -> Limits {
    Limits {
        time_limit: scenario.ipopt.time_limit,
        max_iterations: scenario.ipopt.max_iterations,
        ..Limits::default()
    }
}

/// Solves the program `build` makes for a deadline `time_limit` seconds (`None`: none) after
/// the solve starts, one solve at a time in the process ([`SOLVING`]), with the baseline's
/// options and `limits`; returns how it went and, if it converged, its solution.
pub(crate) fn run<'a, M: Model<NX, NU> + 'a, const NX: usize, const NU: usize>(
    limits: &Limits,
    time_limit: Option<f64>,
    build: impl FnOnce(Option<Instant>) -> Program<'a, M, NX, NU>,
) -> (Solve, Option<Vec<f64>>) {
    // A solve that panicked left nothing behind that the next one reads.
    let _one_at_a_time = SOLVING.lock().unwrap_or_else(|e| e.into_inner());
    let started = Instant::now();
    let deadline = time_limit.map(|s| started + Duration::from_secs_f64(s));
    let (outcome, iterations, solution) = {
        let mut solver = Ipopt::new(build(deadline))
            .expect("a program with variables and a consistent Jacobian");
        let options: [(&str, ipopt::IpoptOption); 5] = [
            ("hessian_approximation", "limited-memory".into()),
            ("print_level", 0.into()),
            ("sb", "yes".into()),
            ("max_iter", (limits.max_iterations as i32).into()),
            ("tol", limits.tolerance.into()),
        ];
        for (name, value) in options {
            solver
                .set_option(name, value)
                .unwrap_or_else(|| panic!("IPOPT refused the option {name}"));
        }
        solver.set_intermediate_callback(Some(nlp::check_deadline));
        let result = solver.solve();
        let iterations = result.solver_data.problem.iterations();
        let timed_out = result.solver_data.problem.timed_out;
        let outcome = match result.status {
            SolveStatus::SolveSucceeded | SolveStatus::SolvedToAcceptableLevel => Outcome::Solved,
            SolveStatus::UserRequestedStop if timed_out => Outcome::TimeLimit,
            status => Outcome::Failed(status),
        };
        let solution = (outcome == Outcome::Solved)
            .then(|| result.solver_data.solution.primal_variables.to_vec());
        (outcome, iterations, solution)
    };
    let solve = Solve {
        outcome,
        iterations,
        wall_s: started.elapsed().as_secs_f64(),
    };
    (solve, solution)
}

/// A receding-horizon IPOPT planner for one or more agents planned jointly: it keeps every
/// agent's plan between ticks.
#[derive(Clone, Debug)]
pub struct Planner<M, const NX: usize, const NU: usize> {
    model: M,
    settings: Settings<NX, NU>,
    limits: Limits,
    goals: Vec<[f64; NX]>,
    /// `[a][t][j]` flattened: every agent's plan over the horizon.
    plan: Vec<f64>,
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> Planner<M, NX, NU> {
    /// A planner for agents going to `goals`, every plan the model's rest control (clamped to
    /// the bounds).
    pub fn new(
        model: M,
        settings: Settings<NX, NU>,
        limits: Limits,
        goals: Vec<[f64; NX]>,
    ) -> Self {
        let rest = model.rest_control();
        let b = &settings.bounds;
        let rest: [f64; NU] = core::array::from_fn(|j| rest[j].clamp(b.lower[j], b.upper[j]));
        let plan = (0..goals.len() * settings.horizon)
            .flat_map(|_| rest)
            .collect();
        Planner {
            model,
            settings,
            limits,
            goals,
            plan,
        }
    }

    /// Solves the tick from the agents' states `x0`, keeping clear of `predicted`: the plan
    /// becomes IPOPT's solution if it converged in time, else stays as it was.
    pub fn tick(&mut self, x0: &[[f64; NX]], predicted: &[Predicted]) -> Solve {
        assert_eq!(x0.len(), self.goals.len(), "one state per agent");
        let goals = Goals::Joint(&self.goals);
        let (solve, solution) = run(&self.limits, self.limits.time_limit, |deadline| {
            Program::new(
                &self.model,
                &self.settings,
                x0,
                goals,
                predicted,
                &self.plan,
                deadline,
            )
        });
        if let Some(solution) = solution {
            self.plan = solution;
        }
        solve
    }

    /// Agent `a`'s control now: the first of its plan.
    pub fn control(&self, a: usize) -> [f64; NU] {
        core::array::from_fn(|j| self.plan[a * self.settings.horizon * NU + j])
    }

    /// Agent `a`'s plan over the horizon.
    pub fn plan(&self, a: usize) -> Vec<[f64; NU]> {
        let h = self.settings.horizon;
        (0..h)
            .map(|t| core::array::from_fn(|j| self.plan[(a * h + t) * NU + j]))
            .collect()
    }

    /// Drops the applied step of every plan and repeats its last: the next tick's start.
    pub fn shift(&mut self) {
        let h = self.settings.horizon;
        for a in 0..self.goals.len() {
            let p = &mut self.plan[a * h * NU..(a + 1) * h * NU];
            p.copy_within(NU.., 0);
            let last = (h - 1) * NU;
            if h > 1 {
                p.copy_within(last - NU..last, last);
            }
        }
    }

    /// The agents' positions over their plans from `x0` (`[a][t]` after step `t + 1`): what
    /// others are told to keep clear of.
    pub fn predicted(&self, x0: &[[f64; NX]]) -> Vec<Vec<[f64; 3]>> {
        x0.iter()
            .enumerate()
            .map(|(a, x)| {
                let mut x = *x;
                self.plan(a)
                    .iter()
                    .map(|u| {
                        x = self.model.step(&x, u, self.settings.dt);
                        M::position(&x)
                    })
                    .collect()
            })
            .collect()
    }

    /// The program's settings.
    pub fn settings(&self) -> &Settings<NX, NU> {
        &self.settings
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dss_core::Unicycle;

    fn settings(discs: Vec<Disc>) -> Settings<3, 2> {
        let cost = ([1.0, 1.0, 0.0], [10.0, 10.0, 0.0], [0.01, 0.01]);
        nlp::unicycle_settings(20, cost, 0.1, discs)
    }

    /// A planner of unicycles to `goals` on [`settings`] without discs.
    fn planner(limits: Limits, goals: Vec<[f64; 3]>) -> Planner<Unicycle, 3, 2> {
        Planner::new(Unicycle, settings(Vec::new()), limits, goals)
    }

    /// Runs `ticks` ticks of the receding-horizon loop; returns the states and every solve.
    fn drive(
        planner: &mut Planner<Unicycle, 3, 2>,
        x: &mut [[f64; 3]],
        ticks: usize,
    ) -> Vec<Solve> {
        let mut solves = Vec::new();
        for _ in 0..ticks {
            solves.push(planner.tick(x, &[]));
            for (a, xa) in x.iter_mut().enumerate() {
                *xa = Model::step(&Unicycle, xa, &planner.control(a), 0.1);
            }
            planner.shift();
        }
        solves
    }

    #[test]
    fn one_agent_reaches_its_goal_around_a_disc() {
        let disc = Disc {
            center: [1.5, 0.05],
            radius: 0.4,
        };
        let mut planner = Planner::new(
            Unicycle,
            settings(vec![disc]),
            Limits::default(),
            vec![[3.0, 0.0, 0.0]],
        );
        let mut x = vec![[0.0, 0.0, 0.0]];
        let mut closest = f64::INFINITY;
        let mut solves = Vec::new();
        for _ in 0..80 {
            solves.push(planner.tick(&x, &[]));
            x[0] = Model::step(&Unicycle, &x[0], &planner.control(0), 0.1);
            planner.shift();
            let d =
                ((x[0][0] - disc.center[0]).powi(2) + (x[0][1] - disc.center[1]).powi(2)).sqrt();
            closest = closest.min(d);
        }
        let error = ((x[0][0] - 3.0).powi(2) + x[0][1].powi(2)).sqrt();
        assert!(error < 0.1, "ended at {:?}", x[0]);
        assert!(
            closest >= disc.radius + 0.1,
            "came within {closest} of the disc's centre"
        );
        let solved = solves
            .iter()
            .filter(|s| s.outcome == Outcome::Solved)
            .count();
        // Near the disc IPOPT sometimes fails (restoration, iteration limit); the agent then
        // holds its plan, and most ticks converge.
        assert!(solved >= 72, "{solved} of 80 solves converged: {solves:?}");
    }

    #[test]
    fn two_agents_swap_jointly_without_touching() {
        let goals = vec![[2.0, 0.0, 0.0], [0.0, 0.0, std::f64::consts::PI]];
        let mut planner = planner(Limits::default(), goals);
        let mut x = vec![[0.0, 0.0, 0.0], [2.0, 0.0, std::f64::consts::PI]];
        let mut closest = f64::INFINITY;
        for _ in 0..100 {
            drive(&mut planner, &mut x, 1);
            closest =
                closest.min(((x[0][0] - x[1][0]).powi(2) + (x[0][1] - x[1][1]).powi(2)).sqrt());
        }
        for (a, goal) in [[2.0, 0.0], [0.0, 0.0]].iter().enumerate() {
            let e = ((x[a][0] - goal[0]).powi(2) + (x[a][1] - goal[1]).powi(2)).sqrt();
            assert!(e < 0.15, "agent {a} ended at {:?}", x[a]);
        }
        assert!(closest >= 0.2, "the agents came within {closest} m");
    }

    #[test]
    fn a_tick_past_its_time_limit_holds_the_previous_plan() {
        let limits = Limits {
            time_limit: Some(0.0),
            ..Limits::default()
        };
        let mut planner = planner(limits, vec![[3.0, 0.0, 0.0]]);
        let before = planner.plan(0);
        let s = planner.tick(&[[0.0, 0.0, 0.0]], &[]);
        assert_eq!(s.outcome, Outcome::TimeLimit);
        assert_eq!(planner.plan(0), before);
        let mut c = IpoptCounters::default();
        c.add_tick(&[s]);
        assert!(c.hit_time_limit());
        assert_eq!((c.solves, c.solved, c.ticks_not_solved), (1, 0, 1));
    }

    #[test]
    fn the_summary_line_leads_with_the_time_limit() {
        let mut c = IpoptCounters::default();
        c.add_tick(&[Solve {
            outcome: Outcome::Failed(SolveStatus::RestorationFailed),
            iterations: 7,
            wall_s: 0.5,
        }]);
        let line = summary_line(&c);
        assert!(line.starts_with("ipopt: 1 solves, 0 converged, 0 stopped by the time limit, 1 failed (1 RestorationFailed)"), "{line}");
        c.add_tick(&[Solve {
            outcome: Outcome::TimeLimit,
            iterations: 3,
            wall_s: 1.0,
        }]);
        assert!(
            summary_line(&c).starts_with("ipopt: time limit; 2 solves"),
            "{}",
            summary_line(&c)
        );
    }

    #[test]
    fn shifting_drops_the_first_step_and_repeats_the_last() {
        let mut s = settings(Vec::new());
        s.horizon = 3;
        let mut planner = Planner::new(Unicycle, s, Limits::default(), vec![[0.0; 3]; 2]);
        planner.plan = (0..12).map(|k| k as f64).collect();
        planner.shift();
        assert_eq!(
            planner.plan,
            [2., 3., 4., 5., 4., 5., 8., 9., 10., 11., 10., 11.]
        );
    }
}
