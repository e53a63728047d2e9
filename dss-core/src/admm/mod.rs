//! ADMM consensus between neighbouring agents: the "distributed" in distributed stochastic search
//! (paper Sec. III).
//!
//! Agent `i` optimises the augmented control sequence `[u_i, u^i_j for j in E_i]`: its own plan
//! (block 0 of the solver) and one *copy* per neighbour `j` (blocks 1..), its belief of `j`'s plan.
//! Each copy is rolled out from `j`'s state as heard at the start of the tick. The local cost is
//!
//! `L_i = J_i(x_i, u_i) + penalty * collisions(i, copies, obstacles)
//!        + sum_blocks sum_t [lam' (x - y) + rho/2 |x - y|^2 + xi' (u - z) + mu/2 |u - z|^2]`
//!
//! where `y_j, z_j` is agent `j`'s *global* (consensus) trajectory and `lam, xi` are the duals
//! agent `i` keeps for each block. One ADMM round, all agents in parallel:
//! 1. [`Agent::local_update`]: SS on `L_i` (or [`Agent::local_update_with`]: another solver on
//!    it, the module `hook`); then [`Agent::copy`] gives, for each neighbour `j`,
//!    the copy to send to `j`.
//! 2. [`Agent::hear_copy`] collects the copies others hold of `i`; [`Agent::global_update`] sets
//!    `y_i, z_i` to the mean of `i`'s own trajectory and those copies, to be broadcast.
//! 3. [`Agent::hear_global`] collects the neighbours' globals; [`Agent::dual_update`] does
//!    `lam += rho (x - y)`, `xi += mu (u - z)` for every block and reports the primal residual.
//!
//! The global is the plain mean of the copies. The paper's form, the mean of `copy + lam / rho`,
//! is the same here: with every dual starting at zero and updated against the same global, the
//! duals of the holders of one agent's trajectory sum to zero after every round.
//!
//! **Neighbourhood.** [`Agent::hear_state`] keeps, at most, the `max_neighbours` nearest agents
//! within `neighbour_radius` whose state it heard this tick; [`Agent::select_neighbours`] makes
//! them the neighbourhood of the tick. With [`Selection::Approach`] it keeps up to `B - 1` and
//! selects those whose announced plans come near its own (the module `approach`). A neighbour that stays keeps its copy plan, global and duals (all
//! shifted by one step at each tick, like the warm start); a new neighbour's copy starts from
//! rest, with zero duals and no global until one arrives.
//!
//! **Loss.** Nothing here waits for a message. A copy of `i` that does not arrive in a round is
//! replaced by the last copy received from that holder while it is at most `max_age` ticks old,
//! then dropped from the mean; a missing global `y_j` is replaced by the last one received, also
//! aged out after `max_age` ticks, after which the block has no consensus term (the copy follows
//! only `i`'s own collision avoidance). A neighbour whose state message is lost stays a neighbour
//! for up to `max_age` ticks at its predicted state (the first step of its global, or of the
//! copy's plan when no global is fresh), then leaves the neighbourhood and *falls silent*: for
//! `silent_hold` ticks, or until it is heard again, the own plan treats its last heard position
//! as a standing agent (a robot that crashed or lost its radio is still there). The agent keeps
//! producing a plan whatever arrives.

mod agent;
mod approach;
mod config;
mod copies;
mod hook;
mod lagrangian;
mod neighbours;
mod trajectory;

pub use agent::Agent;
pub(crate) use agent::Consensus;
pub use approach::Selection;
pub use config::AgentConfig;
pub use hook::{Block, LocalSolver, Solving};
pub use lagrangian::LocalProblem;
pub use lagrangian::Residual;
pub use trajectory::Trajectory;
