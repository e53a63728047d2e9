//! QEMU riscv32 virt (`-bios none`): the 16550 UART at 0x1000_0000 for the link, `minstret`
//! (instructions retired; under `-icount` QEMU derives it from the instruction count) as the
//! counter.

use super::semihosting;
use core::ptr::{read_volatile, write_volatile};

pub const MACHINE: &str = "virt";

const UART: usize = 0x1000_0000;
const THR_RBR: usize = 0;
const LSR: usize = 5;
const LSR_DATA_READY: u8 = 1 << 0;
const LSR_THR_EMPTY: u8 = 1 << 5;

fn r(offset: usize) -> u8 {
    // SAFETY: a register of the virt machine's 16550.
    unsafe { read_volatile((UART + offset) as *const u8) }
}

/// The stack region: from the end of the statics (`__sheap`, the heap being empty) to
/// `_stack_start`.
pub fn stack_bounds() -> (usize, usize) {
    extern "C" {
        static __sheap: u32;
        static _stack_start: u32;
    }
    (
        &raw const __sheap as usize,
        &raw const _stack_start as usize,
    )
}

pub struct Fw;

impl Fw {
    pub fn init() -> Self {
        Fw
    }
}

impl firmware_sim::Board for Fw {
    fn print(&mut self, text: &str) {
        semihosting::print(text);
    }

    fn uart_write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            while r(LSR) & LSR_THR_EMPTY == 0 {}
            // SAFETY: the 16550's transmit register.
            unsafe { write_volatile((UART + THR_RBR) as *mut u8, b) };
        }
    }

    fn uart_read(&mut self, buf: &mut [u8]) -> usize {
        let mut n = 0;
        while n < buf.len() && r(LSR) & LSR_DATA_READY != 0 {
            buf[n] = r(THR_RBR);
            n += 1;
        }
        n
    }

    fn instructions(&mut self) -> Option<u64> {
        loop {
            let (hi, lo, hi2): (u32, u32, u32);
            // SAFETY: reads the machine-mode instret counter.
            unsafe {
                core::arch::asm!(
                    "csrr {0}, minstreth",
                    "csrr {1}, minstret",
                    "csrr {2}, minstreth",
                    out(reg) hi,
                    out(reg) lo,
                    out(reg) hi2,
                );
            }
            if hi == hi2 {
                return Some(((hi as u64) << 32) | lo as u64);
            }
        }
    }

    fn stack_high_water(&mut self) -> Option<usize> {
        let (lo, hi) = stack_bounds();
        Some(super::stack_high_water(lo, hi))
    }

    fn repaint_stack(&mut self) {
        super::paint_stack(stack_bounds().0);
    }
}
