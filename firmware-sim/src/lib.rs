#![no_std]
#![deny(unsafe_code)]
//! The agent core as microcontroller firmware.
//!
//! This crate holds what the firmware does, independent of the board: the reference problem (a
//! fixed, seeded single-agent MPC solve whose plan must be bit-identical on every target and on
//! the host), and the distributed agent's control loop ([`run`]): read the state, one ADMM tick
//! on dss-core's [`TickDriver`] (discovery, neighbour selection, rounds of local/global/dual
//! updates) over a [`UartLink`]: every message COBS-framed onto the UART, every UART byte fed
//! through a [`CobsAccumulator`] into [`Agent::receive`](dss_core::Agent); then the control
//! applied with the dynamics, one line printed per tick. The board (console, UART, instruction counter, stack paint) is the [`Board`]
//! trait; the drivers live in the binary (`src/main.rs`), one per QEMU machine.
//!
//! With feature `defmt`, the bare targets also log the banner, every tick and any error through
//! defmt (the binary's global logger writes its frames to semihosting stderr); see `log`.
//!
//! Two builds: the default one runs the reference solve and a [`ReferenceAgent`] (M = 64,
//! H = 20, up to K = 4 neighbours); feature `paper-size` runs a [`PaperAgent`] (M = 1024,
//! H = 30, K = 8) for the footprint and cost figures. Both end with a tick against K phantom
//! neighbours, whose messages enter through the same receive path as UART bytes, so that the
//! measured tick optimises B = K + 1 blocks. The agent is the caller's: [`run`] configures it
//! in place ([`configure_agent`], [`Agent::reset`](dss_core::Agent::reset)), so that the
//! firmware keeps it in a `static` (`.bss`), never built or moved on the stack.
//!
//! # Number type
//!
//! Everything here (reference solve, agent, its dynamics and cost, the executed state) is
//! generic over [`FwScalar`]: `f32` or [`Fix32`] (Q16.16, saturating, integer-only; see
//! `dss_core::fixed`). A firmware binary runs one of them, [`FirmwareScalar`], chosen per
//! target by `build.rs`, which sets `cfg(fw_scalar = "f32" | "fix32")`:
//!
//! | target | default | feature `float` | feature `fixed-point` |
//! |---|---|---|---|
//! | Cortex-M0 (`thumbv6m-none-eabi`, no FPU) | `Fix32` | `f32` (soft-float) | `Fix32` |
//! | Cortex-M4F (`thumbv7em-none-eabihf`), RISC-V (`riscv32imac`) | `f32` | `f32` | `Fix32` |
//!
//! (With both features on, `fixed-point` wins: features are additive.) The host binary is built without either and runs
//! both types by argument (`firmware-sim [plan] [f32|fix32]`, `firmware-sim firmware
//! [f32|fix32]`), so that `scripts/firmware.sh` can check each target's plan, ticks and UART
//! bytes bit for bit against the host run in the same number type: `f32` by IEEE-754
//! arithmetic (soft-float on the M0 included), `Fix32` by integer arithmetic. The wire carries
//! `f32` in both cases (`dss_core::wire`: `to_f64() as f32` out, `from_f64` in, both exact
//! conversions). The M0's `float` build exists to measure soft-float `f32` against `Fix32` on
//! the same problem (`scripts/firmware.sh` runs both and prints the ratio).

mod agent;
mod board;
mod console;
mod link;
mod log;
mod phantoms;
mod program;
mod reference;
mod scalar;
pub mod swarm;

pub use agent::{
    configure_agent, unicycle_config, variant, FirmwareAgent, PaperAgent, ReferenceAgent,
    AGENT_MSG_CAPACITY, AGENT_SEED, DT, FRAME_CAP, PAPER_MSG_CAPACITY, PHANTOMS, ROUNDS,
    SS_ITERATIONS,
};
pub use board::Board;
pub use console::{write_plan_hex, Fixed};
pub use dss_core::Fix32;
pub use link::{Port, UartLink};
pub use program::{run, Failure};
pub use reference::{reference_config, solve_reference, ReferenceSolver, HORIZON, SAMPLES};
pub use scalar::{FirmwareScalar, FwScalar};
