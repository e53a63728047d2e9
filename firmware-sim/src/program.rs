//! The firmware program: the reference solve, then the agent's control loop, one line printed
//! per step.

use crate::agent::{configure_agent, variant, FirmwareAgent, DT, PHANTOMS, ROUNDS, SS_ITERATIONS};
use crate::board::{Board, Meter, StackPeak};
use crate::console::{say, Fixed};
use crate::link::Port;
use crate::log;
use crate::phantoms::Phantoms;
use crate::scalar::{c, FwScalar};
#[cfg(not(feature = "paper-size"))]
use crate::{
    console::{write_plan_hex, Console},
    reference::{reference_config, solve_reference, ReferenceSolver, HORIZON, SAMPLES},
};
#[cfg(not(feature = "paper-size"))]
use core::fmt::Write;
use dss_core::{Dynamics, Phase, TickDriver, TickError, Unicycle};

/// Why the firmware stopped early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Failure(pub &'static str);

/// What one tick did.
struct TickReport<S> {
    control: [S; 2],
    neighbours: usize,
    /// Instructions of the whole tick (the agent's part), of its rounds, and of the SS
    /// (local updates) inside them.
    tick: u64,
    rounds: u64,
    local: u64,
}

/// One distributed control tick from state `x` on the [`TickDriver`]: every message onto the
/// UART, every received byte into the agent. With `phantoms`, their messages arrive after the
/// UART's at each phase that hears.
fn control_tick<S: FwScalar, B: Board>(
    board: &mut B,
    agent: &mut FirmwareAgent<S>,
    port: &mut Port,
    tick: u32,
    x: &[S; 3],
    mut phantoms: Option<&mut Phantoms>,
) -> Result<TickReport<S>, Failure> {
    let (mut whole, mut rounds, mut local) = (Meter::default(), Meter::default(), Meter::default());
    let mut driver = TickDriver::<S>::new();
    whole.start(board);
    driver
        .begin(agent, &mut port.on(board), tick, x)
        .map_err(failure)?;
    loop {
        if let Some(Phase::Local { .. }) = driver.next_phase() {
            rounds.start(board);
            local.start(board);
        }
        let phase = driver.step(agent, &mut port.on(board)).map_err(failure)?;
        let in_round = match phase {
            Phase::Local { .. } => {
                local.stop(board);
                if let Some(Err(_)) = driver.report().local {
                    return Err(Failure("local_update"));
                }
                continue;
            }
            Phase::Dual { .. } => {
                rounds.stop(board);
                continue;
            }
            Phase::Control => break,
            Phase::HearStates => false,
            Phase::HearCopies { .. } | Phase::HearGlobals { .. } => true,
            _ => continue,
        };
        let Some(p) = phantoms.as_deref_mut() else {
            continue;
        };
        for k in 0..PHANTOMS {
            whole.stop(board);
            if in_round {
                rounds.stop(board);
            }
            let n = match phase {
                Phase::HearStates => p.state(k, tick),
                Phase::HearCopies { round } => p.copy(k, agent, round),
                Phase::HearGlobals { round } => p.global(k, agent, round),
                _ => 0,
            };
            whole.start(board);
            if in_round {
                rounds.start(board);
            }
            port.feed(agent, &p.frame[..n]);
        }
    }
    let control = agent.control();
    whole.stop(board);
    Ok(TickReport {
        control,
        neighbours: driver.report().neighbours,
        tick: whole.total,
        rounds: rounds.total,
        local: local.total,
    })
}

/// What a failed tick prints.
fn failure(e: TickError<Failure>) -> Failure {
    match e {
        TickError::Link(f) => f,
        TickError::Begin(_) => Failure("begin_tick"),
        TickError::Outbox(_) => Failure("message"),
        _ => Failure("tick order"),
    }
}

/// The reference solve: prints `plan <hex>`.
#[cfg(not(feature = "paper-size"))]
#[inline(never)]
fn reference_solve<S: FwScalar, B: Board>(board: &mut B) -> Result<(), Failure> {
    // Built once, where it is used (10.8 KB), and configured in place.
    let mut solver = ReferenceSolver::<S>::unconfigured();
    solver
        .configure(reference_config())
        .map_err(|_| Failure("config"))?;
    let solver = &mut solver;
    let mut meter = Meter::default();
    meter.start(board);
    solve_reference(solver).map_err(|_| Failure("solve"))?;
    meter.stop(board);
    let mut console = Console::new(board);
    let _ = console.write_str("plan ");
    let _ = write_plan_hex(&mut console, solver.plan(0));
    let _ = console.write_str("\n");
    console.flush();
    if board.instructions().is_some() {
        say(
            board,
            format_args!(
                "measure reference-solve instructions {} (M={SAMPLES} H={HORIZON}, 2 SS iterations, {})\n",
                meter.total,
                S::NAME,
            ),
        );
    }
    Ok(())
}

/// The control loop: configures `agent` in place, runs [`variant::LONE_TICKS`] ticks alone,
/// then one with [`PHANTOMS`] phantom neighbours.
#[inline(never)]
fn control_loop<S: FwScalar, B: Board>(
    board: &mut B,
    agent: &mut FirmwareAgent<S>,
    peak: &mut StackPeak,
) -> Result<(), Failure> {
    // In place: the agent (33 KiB at paper size) lives in the caller's storage (a `static` in
    // the firmware) and never passes through the stack.
    configure_agent(agent).map_err(|_| Failure("agent config"))?;
    peak.phase(board, "agent-setup");
    let mut port = Port::new();
    let mut x = [S::ZERO; 3];
    let dt = c(DT as f64);
    let counted = board.instructions().is_some();
    for tick in 0..=variant::LONE_TICKS {
        let mut phantoms = (tick == variant::LONE_TICKS).then(|| Phantoms::around(&x));
        let r = control_tick(board, agent, &mut port, tick, &x, phantoms.as_mut())?;
        x = Unicycle.step(&x, &r.control, dt);
        log::info!(
            "tick {=u32} neighbours={=usize} v={=f32} omega={=f32}",
            tick,
            r.neighbours,
            r.control[0].to_f32(),
            r.control[1].to_f32()
        );
        say(
            board,
            format_args!(
                "tick {tick} neighbours={} v={} omega={} x={} y={} theta={}\n",
                r.neighbours,
                Fixed(r.control[0]),
                Fixed(r.control[1]),
                Fixed(x[0]),
                Fixed(x[1]),
                Fixed(x[2]),
            ),
        );
        if counted {
            say(
                board,
                format_args!(
                    "measure tick {tick} neighbours {} instructions {} rounds {} ss {} (per round {}, per SS iteration {}, {})\n",
                    r.neighbours,
                    r.tick,
                    r.rounds,
                    r.local,
                    r.rounds / ROUNDS as u64,
                    r.local / (ROUNDS * SS_ITERATIONS) as u64,
                    S::NAME,
                ),
            );
        }
    }
    say(
        board,
        format_args!(
            "uart tx-frames={} tx-bytes={} rx-frames={} rx-rejected={}\n",
            port.tx_frames, port.tx_bytes, port.rx_frames, port.rx_rejected
        ),
    );
    peak.phase(board, "agent-loop");
    Ok(())
}

/// The whole firmware program in number type `S` (a firmware binary passes
/// [`FirmwareScalar`]) with `agent` as the agent's storage (the firmware passes its `static`
/// [`Agent::unconfigured`](dss_core::Agent::unconfigured) agent; whatever it holds, it is
/// reset first); returns the exit code (0: every step succeeded).
///
/// Output, one line each: a banner; `plan <hex>` (default build); `tick N ...` per control tick
/// (fixed decimals); the UART counters; `done`. Lines starting `measure ` are measurements
/// (instructions, stack per phase and at its peak) that depend on the compiler and QEMU, not on
/// the algorithm; they are printed only when the board can measure them.
pub fn run<S: FwScalar, B: Board>(
    board: &mut B,
    agent: &mut FirmwareAgent<S>,
    target: &str,
    machine: &str,
) -> i32 {
    say(
        board,
        format_args!(
            "dss firmware {target} on {machine}: {} agent M={} H={} B={} in {}, {ROUNDS} round x {SS_ITERATIONS} SS iterations per tick\n",
            variant::NAME,
            variant::M,
            variant::H,
            variant::B,
            S::NAME,
        ),
    );
    log::info!(
        "dss firmware {=str}: {=str} agent in {=str}",
        target,
        variant::NAME,
        S::NAME
    );
    let mut peak = StackPeak(None);
    #[cfg(not(feature = "paper-size"))]
    {
        if let Err(Failure(what)) = reference_solve::<S, B>(board) {
            log::error!("error {=str}", what);
            say(board, format_args!("error {what}\n"));
            return 1;
        }
        peak.phase(board, "reference-solve");
    }
    if let Err(Failure(what)) = control_loop::<S, B>(board, agent, &mut peak) {
        log::error!("error {=str}", what);
        say(board, format_args!("error {what}\n"));
        return 1;
    }
    if let Some(bytes) = peak.0 {
        say(board, format_args!("measure stack-high-water {bytes}\n"));
    }
    log::info!("done");
    say(board, format_args!("done\n"));
    0
}
