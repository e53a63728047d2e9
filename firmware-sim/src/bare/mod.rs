//! The bare-metal side: runtime entry, panic and fault handlers, semihosting, one board driver
//! per QEMU machine (selected by `cfg(board)`, set by build.rs from the target and features).

mod semihosting;

#[cfg(feature = "defmt")]
mod defmt_logger;

#[cfg(any(board = "an386", board = "an385"))]
#[path = "mps2.rs"]
mod board;
#[cfg(board = "virt")]
#[path = "virt.rs"]
mod board;

use core::panic::PanicInfo;

/// The rustc target triple and the QEMU machine, for the banner.
const TARGET: &str = env!("DSS_TARGET");
const MACHINE: &str = board::MACHINE;

/// The stack paint: cortex-m-rt's value (its `paint-stack` feature paints at reset); the
/// RISC-V entry paints with the same value.
pub const STACK_PAINT: u32 = 0xcccc_cccc;

#[cfg(target_arch = "arm")]
#[cortex_m_rt::entry]
fn main() -> ! {
    firmware()
}

#[cfg(target_arch = "riscv32")]
#[riscv_rt::entry]
fn main() -> ! {
    // riscv-rt does not paint the stack: do it first thing.
    paint_stack(board::stack_bounds().0);
    firmware()
}

/// Paints the free stack, from `lo` (the end of the statics) up to just below the stack pointer.
#[inline(never)]
pub fn paint_stack(lo: usize) {
    let sp: usize;
    // SAFETY: reads the stack pointer.
    unsafe {
        #[cfg(target_arch = "arm")]
        core::arch::asm!("mov {}, sp", out(reg) sp, options(nomem, nostack));
        #[cfg(target_arch = "riscv32")]
        core::arch::asm!("mv {}, sp", out(reg) sp, options(nomem, nostack));
    }
    let mut p = lo;
    // A margin below the stack pointer: nothing here uses the stack, but stay clear of it.
    while p + 64 <= sp {
        // SAFETY: free stack below the current frame, word aligned.
        unsafe { core::ptr::write_volatile(p as *mut u32, STACK_PAINT) };
        p += 4;
    }
}

/// The agent of this build.
#[cfg(feature = "swarm")]
type StoredAgent = firmware_sim::swarm::SwarmAgent;
/// The agent of this build.
#[cfg(not(feature = "swarm"))]
type StoredAgent = firmware_sim::FirmwareAgent<firmware_sim::FirmwareScalar>;

/// The agent, unconfigured until the firmware resets it in place: all zero, so it sits in
/// `.bss` (static RAM, no flash) and is never built or moved on the stack.
static mut AGENT: StoredAgent = StoredAgent::unconfigured(dss_core::Unicycle);

fn firmware() -> ! {
    // SAFETY: `firmware` runs once, from the reset entry, and never returns; no interrupt
    // handler touches AGENT: this is the only reference to it, ever.
    let agent = unsafe { &mut *core::ptr::addr_of_mut!(AGENT) };
    let mut b = board::Fw::init();
    #[cfg(feature = "swarm")]
    let code = firmware_sim::swarm::run_swarm(&mut b, agent, TARGET, MACHINE);
    #[cfg(not(feature = "swarm"))]
    let code = {
        counter_check(&mut b);
        firmware_sim::run::<firmware_sim::FirmwareScalar, _>(&mut b, agent, TARGET, MACHINE)
    };
    semihosting::exit(code)
}

#[cfg(not(feature = "swarm"))]
/// Checks the instruction counter on a loop of known length (two instructions per pass) and
/// prints what it counted: `-icount shift=0` and the board's clock conversion must agree.
fn counter_check(b: &mut board::Fw) {
    use firmware_sim::Board;
    const PASSES: u32 = 1_000_000;
    let Some(t0) = b.instructions() else { return };
    // SAFETY: a register-only countdown loop.
    unsafe {
        #[cfg(target_arch = "arm")]
        core::arch::asm!("2:", "subs {n}, #1", "bne 2b", n = inout(reg) PASSES => _, options(nomem, nostack));
        #[cfg(target_arch = "riscv32")]
        core::arch::asm!("2:", "addi {n}, {n}, -1", "bnez {n}, 2b", n = inout(reg) PASSES => _, options(nomem, nostack));
    }
    let Some(t1) = b.instructions() else { return };
    let mut text = [0u8; 16];
    semihosting::print("measure counter-check loop of 2000000 instructions counted ");
    let n = decimal((t1 - t0).min(u32::MAX as u64) as u32, &mut text);
    semihosting::print(core::str::from_utf8(&text[..n]).unwrap_or("?"));
    semihosting::print("\n");
}

/// Deepest stack use: the distance from the top of the stack to the lowest word whose paint was
/// scrubbed off, scanning up from the bottom `lo` (the end of the statics).
pub fn stack_high_water(lo: usize, hi: usize) -> usize {
    let mut p = lo;
    while p < hi {
        // SAFETY: [lo, hi) is the stack region given by the linker script, word aligned.
        if unsafe { core::ptr::read_volatile(p as *const u32) } != STACK_PAINT {
            break;
        }
        p += 4;
    }
    hi - p
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    let mut line = [0u8; 16];
    let n = info.location().map_or(0, |l| decimal(l.line(), &mut line));
    semihosting::print("panic at line ");
    semihosting::print(core::str::from_utf8(&line[..n]).unwrap_or("?"));
    semihosting::print("\n");
    semihosting::exit(101)
}

/// `v` in decimal into `buf`; returns the length.
fn decimal(mut v: u32, buf: &mut [u8; 16]) -> usize {
    let mut tmp = [0u8; 10];
    let mut n = 0;
    loop {
        tmp[n] = b'0' + (v % 10) as u8;
        n += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    for i in 0..n {
        buf[i] = tmp[n - 1 - i];
    }
    n
}

#[cfg(target_arch = "arm")]
#[cortex_m_rt::exception]
unsafe fn HardFault(_frame: &cortex_m_rt::ExceptionFrame) -> ! {
    semihosting::print("hard fault\n");
    semihosting::exit(3)
}

#[cfg(target_arch = "riscv32")]
#[export_name = "ExceptionHandler"]
fn exception_handler(_frame: &riscv_rt::TrapFrame) -> ! {
    semihosting::print("exception\n");
    semihosting::exit(3)
}
