//! Fixed point against floats: the same seeded problems in `f64`, `f32` and fixed point
//! ([`Fix32`] = Q16.16 for the unicycle and the Dubins car, [`Fix64`] = Q32.32 for the
//! quadcopter, whose paper weights overflow Q16.16).
//!
//! *Per-step trajectory deviation* is the largest distance, over all ticks `t`, between the
//! executed positions of two runs at the same tick `t` (metres). Each run must also reach its
//! goal (single agent: within [`GOAL_TOLERANCE`] = 0.1 m at the end; swarm: within 0.15 m) with
//! zero collisions, exactly as the float runs do.
//!
//! The bounds are a margin above the deviations measured on this tree (stated next to each);
//! a change to the arithmetic that moves a trajectory further than that is a regression to look
//! at, not a bound to raise.

#[path = "../../dss-core/tests/common/mod.rs"]
mod common;

use common::{
    head_on, pair_collisions, unicycle_cost, unicycle_ss, AGENT_RADIUS, SWARM_DT,
    SWARM_HORIZON as H, SWARM_TICKS as TICKS, SWARM_TOLERANCE,
};
use dss_core::{
    Agent, AgentConfig, Dynamics, Fix32, Fix64, InboxError, Obstacle, Scalar, SsConfig,
    TrackingCost, Unicycle,
};
use dss_host::single::{
    quadcopter_paper_weights, run_single, ShapeKind, SingleOutcome, SingleSettings, System,
    GOAL_TOLERANCE,
};

/// Largest per-tick distance between two position traces.
fn max_deviation(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

fn assert_success(name: &str, out: &SingleOutcome) {
    assert_eq!(out.collisions, 0, "{name}: collided");
    assert!(
        out.final_error < GOAL_TOLERANCE,
        "{name}: ended {:.4} m from the goal",
        out.final_error
    );
    assert_eq!(out.rejected_samples, 0, "{name}: rejected samples");
}

/// Bounds (metres) on the largest per-tick position deviation between two runs.
struct Bounds {
    f32_vs_f64: f64,
    fixed_vs_f32: f64,
    fixed_vs_f64: f64,
    /// `fixed_vs_f32` over the first [`EARLY`] ticks only, before the first decision at the
    /// obstacle: the arithmetic's own drift, before two planners' choices part.
    early_fixed_vs_f32: f64,
}

/// Ticks of the early-phase check (0.3 s; the obstacle is reached after about 1 s).
const EARLY: usize = 15;

/// Runs `system` (Tsallis, seed 1, the default settings: M = 256, 3 SS iterations, 300 ticks)
/// in f64, f32 and `Fx`; checks the outcomes and the deviation bounds.
fn single<Fx: Scalar>(system: System, bounds: Bounds) {
    let settings = SingleSettings::default();
    let kind = ShapeKind::Tsallis;
    let r64 = run_single::<f64>(system, kind, &settings);
    let r32 = run_single::<f32>(system, kind, &settings);
    let rfx = run_single::<Fx>(system, kind, &settings);
    let d32 = max_deviation(&r32.positions, &r64.positions);
    let dfx = max_deviation(&rfx.positions, &r32.positions);
    let dfx64 = max_deviation(&rfx.positions, &r64.positions);
    let early = max_deviation(&rfx.positions[..=EARLY], &r32.positions[..=EARLY]);
    eprintln!(
        "{}: max per-step deviation f32 vs f64 {d32:.3e} m, fixed vs f32 {dfx:.3e} m \
         (first {EARLY} ticks {early:.3e} m), fixed vs f64 {dfx64:.3e} m; \
         arrival f64/f32/fixed {:?}/{:?}/{:?}, final error {:.4}/{:.4}/{:.4} m",
        system.name(),
        r64.arrived_at,
        r32.arrived_at,
        rfx.arrived_at,
        r64.final_error,
        r32.final_error,
        rfx.final_error
    );
    for (name, out) in [("f64", &r64), ("f32", &r32), ("fixed", &rfx)] {
        assert_success(&format!("{} {name}", system.name()), out);
    }
    let name = system.name();
    assert!(d32 <= bounds.f32_vs_f64, "{name}: f32 vs f64 {d32}");
    assert!(dfx <= bounds.fixed_vs_f32, "{name}: fixed vs f32 {dfx}");
    assert!(dfx64 <= bounds.fixed_vs_f64, "{name}: fixed vs f64 {dfx64}");
    assert!(
        early <= bounds.early_fixed_vs_f32,
        "{name}: fixed vs f32, early {early}"
    );
}

/// Measured (seed 1, Tsallis): f32 vs f64 1.5e-6 m; Fix32 vs f32 5.8e-2 m overall, 9.9e-5 m over
/// the first 15 ticks; arrival at tick 162 (f64, f32) and 164 (Fix32). The overall bound is
/// wide because two runs that differ at the noise level may time their pass of the obstacle
/// differently (one pausing in front of it while the other goes on): timing, not drift, which
/// the bound on the first 15 ticks holds.
#[test]
fn unicycle_fix32_tracks_f32() {
    single::<Fix32>(
        System::Unicycle,
        Bounds {
            f32_vs_f64: 1e-4,
            fixed_vs_f32: 1.25,
            fixed_vs_f64: 1.25,
            early_fixed_vs_f32: 2e-3,
        },
    );
}

/// Measured (seed 1, Tsallis): f32 vs f64 1.6e-5 m; Fix32 vs f32 5.5e-3 m (first 15 ticks
/// 3.0e-5 m).
#[test]
fn dubins_fix32_tracks_f32() {
    single::<Fix32>(
        System::Dubins,
        Bounds {
            f32_vs_f64: 1e-4,
            fixed_vs_f32: 1e-2,
            fixed_vs_f64: 1e-2,
            early_fixed_vs_f32: 5e-4,
        },
    );
}

/// Measured (seed 1, Tsallis): f32 vs f64 1.2e-2 m; Fix64 vs f32 1.1e-2 m, Fix64 vs f64
/// 2.2e-3 m (Q32.32 is closer to f64 than f32 is); first 15 ticks 1.5e-7 m. Past the first ticks
/// the figures are sampling decisions amplified, not arithmetic drift (a different noise
/// generator moves them by a factor of two or more).
#[test]
fn quadcopter_fix64_tracks_f32() {
    single::<Fix64>(
        System::Quadcopter,
        Bounds {
            f32_vs_f64: 0.1,
            fixed_vs_f32: 0.1,
            fixed_vs_f64: 1e-2,
            early_fixed_vs_f32: 1e-5,
        },
    );
}

/// The quadcopter in Q16.16 cannot work: its costs saturate (see the next test), every sample
/// ties at MAX, and the robot flies off (73 m from the goal after 300 ticks). It must still run
/// without a panic, a wrap or a rejected sample.
#[test]
fn quadcopter_in_fix32_saturates_without_panicking() {
    let settings = SingleSettings {
        steps: 50,
        ..SingleSettings::default()
    };
    let out = run_single::<Fix32>(System::Quadcopter, ShapeKind::Tsallis, &settings);
    assert_eq!(out.rejected_samples, 0);
    assert_eq!(out.positions.len(), 51);
}

/// The quadcopter's paper weights (Q = 1000, Qf = 100 Q) overflow Q16.16: the terminal cost of
/// the start state alone is 1e5 x 3^2 = 9e5. Fix32 saturates it (no wrap, no panic), which is
/// why the quadcopter runs in Fix64, where it is exact to the format's resolution.
#[test]
fn quadcopter_costs_overflow_fix32_and_fit_fix64() {
    fn terminal<S: Scalar>() -> (S, S) {
        let (q, qf, goal) = quadcopter_paper_weights();
        let cost = TrackingCost::<S, 12, 4, 0>::new(
            q.map(S::from_f64),
            qf.map(S::from_f64),
            [S::ONE; 4],
            goal.map(S::from_f64),
        );
        let mut start = [S::ZERO; 12];
        start[2] = S::ONE;
        (cost.terminal(&start), cost.stage(&start, &[S::ZERO; 4]))
    }
    let (t32, s32) = terminal::<Fix32>();
    assert_eq!(t32, Fix32::MAX, "saturates, does not wrap");
    assert_eq!(s32.to_f64(), 9000.0, "a stage cost still fits");
    let (t64, s64) = terminal::<Fix64>();
    assert_eq!(t64.to_f64(), 900_000.0);
    assert_eq!(s64.to_f64(), 9000.0);
    // The whole horizon at the start stays far below Fix64's MAX / 2 (the collision marker).
    assert!(30.0 * s64.to_f64() + t64.to_f64() < Fix64::MAX.to_f64() / 1000.0);
}

/// The 1e10 collision penalty saturates to MAX in both formats; a colliding sample's shifted
/// cost is then MAX / 2, behind every collision-free sample.
#[test]
fn collision_penalty_saturates_to_max() {
    let c32 = SsConfig::<Fix32, 2>::new(16, 10, 1, [Fix32::ONE; 2]);
    assert_eq!(c32.collision_penalty, Fix32::MAX);
    assert!(c32.validate::<10, 16>().is_ok());
    let c64 = SsConfig::<Fix64, 4>::new(16, 10, 1, [Fix64::ONE; 4]);
    assert_eq!(c64.collision_penalty, Fix64::MAX);
    assert!(c64.validate::<10, 16>().is_ok());
}

// ---------------------------------------------------------------------------------------------
// Swarm: the 2-agent head-on swap of dss-core/tests/admm_swarm.rs, smaller (M = 128, 5 rounds),
// generic over the number type and with direct delivery through the agent API (no f32 wire).

const M: usize = 128;
const B: usize = 2;
const ROUNDS: usize = 5;

struct SwarmOutcome {
    /// Positions of both agents per tick.
    positions: Vec<Vec<[f64; 3]>>,
    collisions: u32,
    final_errors: Vec<f64>,
}

fn swap<S: Scalar>(seed: u64) -> SwarmOutcome {
    let dt = S::from_f64(SWARM_DT);
    let (mut x, goals) = head_on::<S>();
    let mut agents: Vec<Agent<S, Unicycle, 3, 2, 0, B, H, M>> = goals
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let mut config = AgentConfig::new(i as u16, unicycle_ss(M, H, 2), dt);
            config.rounds = ROUNDS;
            config.seed = seed;
            let mut cost = unicycle_cost(*g);
            cost.agent_radius = S::from_f64(AGENT_RADIUS);
            Agent::new(Unicycle, cost, config).expect("valid agent")
        })
        .collect();
    let n = agents.len();
    let to64 = |x: &[[S; 3]]| -> Vec<[f64; 3]> {
        x.iter()
            .map(|p| [p[0].to_f64(), p[1].to_f64(), 0.0])
            .collect()
    };
    let mut positions = vec![to64(&x)];
    let mut collisions = 0;
    let ok = |r: Result<(), InboxError>| match r {
        Ok(()) | Err(InboxError::NotForMe { .. }) => {}
        Err(e) => panic!("refused: {e}"),
    };
    for tick in 0..TICKS {
        for (a, s) in agents.iter_mut().zip(&x) {
            a.begin_tick(tick, s).expect("finite");
        }
        for i in 0..n {
            for j in 0..n {
                if i != j {
                    ok(agents[j].hear_state(i as u16, &x[i]));
                }
            }
        }
        for a in agents.iter_mut() {
            a.select_neighbours();
        }
        for round in 0..ROUNDS as u16 {
            for a in agents.iter_mut() {
                a.local_update(round).expect("finite");
            }
            let mut copies = Vec::new();
            for (i, a) in agents.iter().enumerate() {
                for j in a.neighbours() {
                    let (x0, u) = a.copy(j).expect("neighbour");
                    copies.push((i as u16, j as usize, x0, u.to_vec()));
                }
            }
            for (from, to, x0, u) in copies {
                ok(agents[to].hear_copy(from, &x0, &u));
            }
            let globals: Vec<_> = agents.iter_mut().map(|a| *a.global_update().0).collect();
            for (i, g) in globals.iter().enumerate() {
                for j in 0..n {
                    if i != j {
                        ok(agents[j].hear_global(i as u16, g));
                    }
                }
            }
            for a in agents.iter_mut() {
                a.dual_update();
            }
        }
        let next: Vec<[S; 3]> = agents
            .iter()
            .zip(&x)
            .map(|(a, s)| Unicycle.step(s, &a.control(), dt))
            .collect();
        // Checked in f64 on the executed motion, the same for every number type.
        collisions += pair_collisions(&to64(&x), &to64(&next), AGENT_RADIUS);
        x = next;
        positions.push(to64(&x));
    }
    let final_errors = x
        .iter()
        .zip(&goals)
        .map(|(p, g)| {
            let d = |k: usize| p[k].to_f64() - g[k].to_f64();
            (d(0).powi(2) + d(1).powi(2)).sqrt()
        })
        .collect();
    SwarmOutcome {
        positions,
        collisions,
        final_errors,
    }
}

fn swarm_deviation(a: &SwarmOutcome, b: &SwarmOutcome) -> f64 {
    let agent = |o: &SwarmOutcome, i: usize| o.positions.iter().map(|p| p[i]).collect::<Vec<_>>();
    (0..2)
        .map(|i| max_deviation(&agent(a, i), &agent(b, i)))
        .fold(0.0, f64::max)
}

#[test]
fn head_on_swap_fix32_tracks_f32() {
    let (r64, r32, rfx) = (swap::<f64>(1), swap::<f32>(1), swap::<Fix32>(1));
    let d32 = swarm_deviation(&r32, &r64);
    let dfx = swarm_deviation(&rfx, &r32);
    eprintln!(
        "swap: f32 vs f64 max per-step deviation {d32:.3e} m, fixed vs f32 {dfx:.3e} m; \
         final errors f64 {:?} f32 {:?} fixed {:?}",
        r64.final_errors, r32.final_errors, rfx.final_errors
    );
    for (name, out) in [("f64", &r64), ("f32", &r32), ("fixed", &rfx)] {
        assert_eq!(out.collisions, 0, "swap {name}: collided");
        for e in &out.final_errors {
            assert!(
                *e < SWARM_TOLERANCE,
                "swap {name}: final errors {:?}",
                out.final_errors
            );
        }
    }
    // Measured: f32 vs f64 1.5e-6 m; Fix32 vs f32 0.84 m overall, 9.3e-5 m over the first
    // EARLY ticks. The agents pass each other at a different moment, which no arithmetic
    // bound covers; both swap with no collision and end within 8 cm of their goals (checked
    // above). The arithmetic's own drift is bounded over the first EARLY ticks, as for a single
    // agent.
    assert!(d32 <= 1e-4, "swap: f32 vs f64 deviation {d32}");
    let early = |o: &SwarmOutcome| SwarmOutcome {
        positions: o.positions[..=EARLY].to_vec(),
        collisions: o.collisions,
        final_errors: Vec::new(),
    };
    let dfx_early = swarm_deviation(&early(&rfx), &early(&r32));
    eprintln!("swap: fixed vs f32 over the first {EARLY} ticks {dfx_early:.3e} m");
    assert!(dfx_early <= 2e-3, "swap: fixed vs f32, early {dfx_early}");
}

#[test]
fn obstacle_types_are_generic() {
    // The single-agent obstacles build in fixed point (used by run_single above).
    let o = Obstacle::Circle {
        center: [Fix32::from_f64(1.5), Fix32::from_f64(0.05)],
        radius: Fix32::from_f64(0.4),
    };
    let p = |x: f64| [Fix32::from_f64(x), Fix32::ZERO, Fix32::ZERO];
    assert!(o.swept_hit(&p(0.0), &p(3.0), Fix32::from_f64(0.1)));
}
