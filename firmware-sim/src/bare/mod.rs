//! The bare-metal side: runtime entry, panic and fault handlers, semihosting, one board driver
//! per QEMU machine (selected by `cfg(board)`, set by build.rs from the target and features).

mod semihosting;

#[cfg(any(board = "an386", board = "an385"))]
#[path = "mps2.rs"]
mod board;
#[cfg(board = "microbit")]
#[path = "microbit.rs"]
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
    // SAFETY: called once, first thing, on the boot stack; paints only below the stack pointer.
    unsafe { board::paint_stack() };
    firmware()
}

fn firmware() -> ! {
    let mut b = board::Fw::init();
    let code = firmware_sim::run(&mut b, TARGET, MACHINE);
    semihosting::exit(code)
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
