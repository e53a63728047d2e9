//! The local update by another solver: the hook through which a caller solves an ADMM round's
//! local problem its own way (dss-host's IPOPT baseline) instead of by the agent's stochastic
//! search, with the same consensus, messages and tick.
//!
//! [`Agent::local_update_with`] gathers the round's [`LocalProblem`] exactly as
//! [`Agent::local_update`] does (one piece of code, `Consensus::with_problem`), hands it and the
//! blocks' current plans to a [`LocalSolver`], and writes the plans it gives back into the
//! agent. [`Agent::solving_with`] wraps an agent and a solver into a [`Participant`] whose
//! local update is that one, so that a [`TickDriver`](crate::TickDriver) steps it through the
//! same phases, in the same order, with the same checks.
//!
//! Nothing here is compiled unless it is used: an agent that never calls the hook (the
//! firmware) carries none of it.

use super::agent::{participant, Consensus};
use super::lagrangian::LocalProblem;
use super::trajectory::Trajectory;
use super::Agent;
use crate::cost::TrackingCost;
use crate::dynamics::Dynamics;
use crate::error::{InboxError, SolveError};
use crate::msg::{Header, Message};
use crate::replay::ReplayGuard;
use crate::scalar::Scalar;
use crate::ss::{Solver, SsStatus};
use crate::tick::{Inbox, Participant};
use crate::wire::{Encoding, OutboxError};
use crate::Residual;

/// A solver of an ADMM round's local problem, in place of the agent's stochastic search.
///
/// `solve` gets the [`LocalProblem`] (block 0 the agent's own plan, block `k + 1` its copy of
/// neighbour `k`; their initial states, globals, duals, `rho`, `mu`, the robot's cost,
/// dynamics, bounds and obstacles, and the positions to avoid) and `plans`, one per block,
/// whose first [`LocalProblem::horizon`] steps hold the block's current controls (the warm
/// start). It writes the new plans there; what it leaves unchanged stays the plan (a solver
/// that fails holds the previous plan by returning without writing). The status it returns is
/// the round's, as the stochastic search's would be. The agent then clamps every control to
/// the bounds; if any is not finite, it keeps none of them and the update is
/// [`SolveError::NonFiniteInput`].
pub trait LocalSolver<S: Scalar, const NX: usize, const NU: usize, const H: usize> {
    /// Solves `problem` from and into `plans` (see the trait).
    fn solve<D: Dynamics<S, NX, NU>, const NO: usize, const B: usize>(
        &mut self,
        problem: &LocalProblem<'_, S, D, NX, NU, NO, B, H>,
        plans: &mut [[[S; NU]; H]],
    ) -> Result<SsStatus<S>, SolveError>;
}

/// One block of a [`LocalProblem`]: what its plan starts from and is tied to.
#[derive(Clone, Copy, Debug)]
pub struct Block<'a, S, const NX: usize, const NU: usize, const H: usize> {
    /// The state its plan is rolled out from (this tick's state for block 0, the neighbour's
    /// heard or predicted state for a copy).
    pub x0: [S; NX],
    /// The global `(y, z)` its trajectory is tied to; `None`: none fresh, no consensus term.
    pub global: Option<&'a Trajectory<S, NX, NU, H>>,
    /// Its duals `(lambda, xi)`: the term is `lambda' (x - y) + rho/2 |x - y|^2 + xi' (u - z) +
    /// mu/2 |u - z|^2` summed over the steps, `x[t]` the state after step `t`.
    pub dual: &'a Trajectory<S, NX, NU, H>,
}

impl<S: Scalar, const NX: usize, const NU: usize, const B: usize, const H: usize>
    Consensus<S, NX, NU, B, H>
{
    /// [`Agent::local_update_with`] of the robot `dynamics` and `cost`, the plans in `solver`.
    pub(super) fn local_update_with<D, L, const NO: usize, const M: usize>(
        &mut self,
        dynamics: &D,
        cost: &TrackingCost<S, NX, NU, NO>,
        solver: &mut Solver<S, NU, B, H, M>,
        round: u16,
        local: &mut L,
    ) -> Result<SsStatus<S>, SolveError>
    where
        D: Dynamics<S, NX, NU>,
        L: LocalSolver<S, NX, NU, H>,
    {
        self.round = round;
        let blocks = 1 + self.neighbours.len();
        let mut plans = [[[S::ZERO; NU]; H]; B];
        for (b, plan) in plans.iter_mut().enumerate().take(blocks) {
            let current = solver.plan(b);
            plan[..current.len()].copy_from_slice(current);
        }
        let status = self.with_problem(dynamics, cost, |problem| {
            local.solve(problem, &mut plans[..blocks])
        })?;
        let finite = plans[..blocks]
            .iter()
            .all(|p| p.iter().flatten().all(|v| v.is_finite()));
        if !finite {
            return Err(SolveError::NonFiniteInput);
        }
        for (b, plan) in plans.iter().enumerate().take(blocks) {
            for (u, new) in solver.plan_mut(b).iter_mut().zip(plan) {
                *u = *new;
                if let Some(bounds) = &self.config.ss.bounds {
                    bounds.clamp(u);
                }
            }
        }
        Ok(status)
    }
}

/// An [`Agent`] whose local updates are solved by a [`LocalSolver`] ([`Agent::solving_with`]).
#[derive(Debug)]
pub struct Solving<'a, A, L> {
    pub(super) agent: &'a mut A,
    pub(super) local: &'a mut L,
}

participant! {
    impl[S, D, L, const NX: usize, const NU: usize, const NO: usize, const B: usize,
        const H: usize, const M: usize] Solving<'_, Agent<S, D, NX, NU, NO, B, H, M>, L>
    where [S: Scalar, D: Dynamics<S, NX, NU>, L: LocalSolver<S, NX, NU, H>],
    |this| this.agent,
    local_update: |round| this.agent.local_update_with(round, this.local),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::ControlBounds;
    use crate::tick::{Link, Phase, TickDriver};
    use crate::{AgentConfig, NoiseKey, SsConfig, Unicycle};
    use std::vec::Vec;

    const N: usize = 256;
    type Robot = Agent<f32, Unicycle, 3, 2, 0, 3, 8, 64>;

    /// Two unicycles head on, 1.2 m apart, each the other's neighbour.
    fn pair() -> [Robot; 2] {
        let make = |id: u16, goal: [f32; 3]| {
            let mut ss = SsConfig::new(64, 8, 3, [0.5, 1.0]);
            ss.bounds = Some(ControlBounds::symmetric([1.0, 2.0]));
            let mut config = AgentConfig::new(id, ss, 0.1);
            config.rounds = 3;
            config.seed = 7;
            let mut cost = TrackingCost::new([1.0, 1.0, 0.0], [5.0, 5.0, 0.0], [0.1, 0.1], goal);
            cost.agent_radius = 0.1;
            Agent::new(Unicycle, cost, config).unwrap()
        };
        [
            make(0, [1.2, 0.0, 0.0]),
            make(1, [0.0, 0.0, core::f32::consts::PI]),
        ]
    }

    const STARTS: [[f32; 3]; 2] = [[0.0, 0.0, 0.0], [1.2, 0.0, core::f32::consts::PI]];

    /// Hands every message to the other agent at the next drain; records the phases run.
    #[derive(Default)]
    struct Loop {
        outbox: Vec<Message<N>>,
        inbox: Vec<Message<N>>,
        phases: Vec<Phase>,
        locals: u32,
    }

    impl Link<N> for Loop {
        type Error = InboxError;

        fn send(&mut self, msg: &Message<N>) -> Result<(), InboxError> {
            self.outbox.push(msg.clone());
            Ok(())
        }

        fn drain<I: Inbox>(&mut self, inbox: &mut I) -> Result<(), InboxError> {
            for msg in self.inbox.drain(..) {
                inbox.receive(&msg)?;
            }
            Ok(())
        }

        fn after<T: Scalar>(
            &mut self,
            phase: Phase,
            report: &crate::TickReport<T>,
        ) -> Result<(), InboxError> {
            self.phases.push(phase);
            if let (Phase::Local { .. }, Some(Ok(_))) = (phase, &report.local) {
                self.locals += 1;
            }
            Ok(())
        }
    }

    /// Both agents' plans.
    type PairPlans = [Vec<[f32; 2]>; 2];

    /// Runs `ticks` ticks of the pair in lock step, the local updates by `local` if given;
    /// returns the links (their phases) and the agents' plans after each tick.
    fn run<L: LocalSolver<f32, 3, 2, 8>>(
        agents: &mut [Robot; 2],
        mut local: Option<&mut [L; 2]>,
        ticks: u32,
    ) -> ([Loop; 2], Vec<PairPlans>) {
        let mut links: [Loop; 2] = Default::default();
        let mut drivers = [TickDriver::<f32>::new(), TickDriver::new()];
        let mut plans = Vec::new();
        for tick in 0..ticks {
            for i in 0..2 {
                drivers[i]
                    .begin(&mut agents[i], &mut links[i], tick, &STARTS[i])
                    .unwrap();
            }
            loop {
                let mut phase = Phase::Control;
                for i in 0..2 {
                    phase = match local.as_deref_mut() {
                        Some(l) => {
                            let mut p = agents[i].solving_with(&mut l[i]);
                            drivers[i].advance(&mut p, &mut links[i]).unwrap()
                        }
                        None => drivers[i].advance(&mut agents[i], &mut links[i]).unwrap(),
                    };
                }
                let [a, b] = &mut links;
                b.inbox.append(&mut a.outbox);
                a.inbox.append(&mut b.outbox);
                if phase == Phase::Control {
                    break;
                }
            }
            plans.push([agents[0].plan().to_vec(), agents[1].plan().to_vec()]);
        }
        (links, plans)
    }

    /// What a [`Scripted`] solver does with the plans.
    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Script {
        /// Keeps every plan as it is (the warm start).
        Keep,
        /// Writes a non-finite control into the copy block.
        NonFinite,
        /// Checks the problem's blocks and moves the own plan far past the bounds.
        PastBounds,
        /// The agent's own stochastic search: a solver of the agent's SS configuration on the
        /// hook's plans, with the noise key of the agent's round.
        Search(SsConfig<f32, 2>, NoiseKey),
    }

    /// A solver that follows its script and counts its calls.
    struct Scripted {
        script: Script,
        calls: u32,
        blocks: usize,
    }

    impl Scripted {
        fn new(script: Script) -> Self {
            Scripted {
                script,
                calls: 0,
                blocks: 0,
            }
        }
    }

    impl LocalSolver<f32, 3, 2, 8> for Scripted {
        fn solve<D: Dynamics<f32, 3, 2>, const NO: usize, const B: usize>(
            &mut self,
            problem: &LocalProblem<'_, f32, D, 3, 2, NO, B, 8>,
            plans: &mut [[[f32; 2]; 8]],
        ) -> Result<SsStatus<f32>, SolveError> {
            assert_eq!(plans.len(), problem.blocks());
            assert_eq!(problem.horizon(), 8);
            assert!(problem.block(problem.blocks()).is_none());
            self.calls += 1;
            self.blocks = self.blocks.max(problem.blocks());
            match self.script {
                Script::Search(config, key) => {
                    let mut solver = Solver::<f32, 2, B, 8, 64>::new(config).unwrap();
                    for (b, plan) in plans.iter().enumerate() {
                        solver.plan_mut(b).copy_from_slice(plan);
                    }
                    let status = solver.solve(problem, key);
                    for (b, plan) in plans.iter_mut().enumerate() {
                        plan.copy_from_slice(solver.plan(b));
                    }
                    return status;
                }
                Script::Keep => {}
                Script::NonFinite => {
                    plans[0][0] = [5.0, -5.0];
                    plans[1][3][1] = f32::NAN;
                }
                Script::PastBounds => {
                    let own = problem.block(0).unwrap();
                    assert_eq!(own.x0, STARTS[0]);
                    assert!(own.global.is_some(), "a global after the first tick");
                    assert_eq!(problem.block(1).unwrap().x0, STARTS[1]);
                    assert!(problem.silent().is_empty() && problem.passing().is_empty());
                    assert!(problem.announced(1).is_none());
                    plans[0][0] = [5.0, -5.0];
                }
            }
            Ok(SsStatus::default())
        }
    }

    #[test]
    fn a_solver_that_keeps_the_warm_start_runs_the_same_phases_and_keeps_the_plans() {
        let mut by_ss = pair();
        let (ss_links, _) = run::<Scripted>(&mut by_ss, None, 2);
        let mut hooked = pair();
        let rest = hooked[0].plan().to_vec();
        let mut local = [0, 1].map(|_| Scripted::new(Script::Keep));
        let (links, plans) = run(&mut hooked, Some(&mut local), 2);
        for i in 0..2 {
            assert_eq!(links[i].phases, ss_links[i].phases);
            assert_eq!(links[i].locals, 2 * 3, "every round's local update ran");
            assert_eq!((local[i].calls, local[i].blocks), (2 * 3, 2));
        }
        // Each agent's plan is the rest control it started from; its copy of the other too.
        assert!(plans.iter().flatten().all(|p| p == &rest), "{plans:?}");
        assert_eq!(hooked[0].copy(1).unwrap().1, &rest[..]);
    }

    #[test]
    fn the_stochastic_search_through_the_hook_is_bit_identical_to_the_local_update() {
        let mut by_ss = pair();
        let mut hooked = pair();
        // Two ticks of the pair, then the next round both ways on a copy of each.
        run::<Scripted>(&mut by_ss, None, 2);
        run::<Scripted>(&mut hooked, None, 2);
        for i in 0..2 {
            let config = by_ss[i].config();
            let key = NoiseKey {
                seed: config.seed,
                agent: config.id as u32,
                tick: by_ss[i].tick(),
                round: 1,
                iteration: 0,
            };
            let mut ss = Scripted::new(Script::Search(config.ss, key));
            let a = by_ss[i].local_update(1).unwrap();
            let b = hooked[i].local_update_with(1, &mut ss).unwrap();
            assert_eq!(a, b);
            assert!(a.iterations > 0);
            assert_eq!(hooked[i].round(), 1);
            let bits = |r: &Robot, b: usize| -> Vec<u32> {
                let plan = match b {
                    0 => r.plan(),
                    _ => r.copy(1 - r.id()).unwrap().1,
                };
                plan.iter().flatten().map(|v| v.to_bits()).collect()
            };
            for b in 0..2 {
                assert_eq!(
                    bits(&by_ss[i], b),
                    bits(&hooked[i], b),
                    "agent {i} block {b}"
                );
            }
            assert_ne!(
                by_ss[i].plan(),
                pair()[i].plan(),
                "the search moved the plan"
            );
        }
    }

    #[test]
    fn the_plans_come_back_clamped_and_a_non_finite_one_is_refused() {
        let mut agents = pair();
        run::<Scripted>(&mut agents, None, 1);
        let [a, _] = &mut agents;
        let before = a.plan().to_vec();
        assert_eq!(
            a.local_update_with(0, &mut Scripted::new(Script::NonFinite)),
            Err(SolveError::NonFiniteInput)
        );
        assert_eq!(a.plan(), &before[..], "nothing written");
        a.local_update_with(0, &mut Scripted::new(Script::PastBounds))
            .unwrap();
        assert_eq!(a.plan()[0], [1.0, -2.0], "clamped to the bounds");
        assert_eq!(&a.plan()[1..], &before[1..]);
    }
}
