//! QEMU microbit (BBC micro:bit v1, nRF51822, Cortex-M0, 16 KiB RAM): UART0 for the link,
//! TIMER0 (16 MHz, 32 bits, wraps tracked in software) as the counter (the nRF51 has no
//! SysTick).

use super::semihosting;
use core::ptr::{read_volatile, write_volatile};

pub const MACHINE: &str = "microbit";

const UART0: usize = 0x4000_2000;
const TASKS_STARTRX: usize = 0x000;
const TASKS_STARTTX: usize = 0x008;
const EVENTS_RXDRDY: usize = 0x108;
const EVENTS_TXDRDY: usize = 0x11c;
const ENABLE: usize = 0x500;
const RXD: usize = 0x518;
const TXD: usize = 0x51c;

const TIMER0: usize = 0x4000_8000;
const TASKS_START: usize = 0x000;
const TASKS_CLEAR: usize = 0x00c;
const TASKS_CAPTURE0: usize = 0x040;
const MODE: usize = 0x504;
const BITMODE: usize = 0x508;
const PRESCALER: usize = 0x510;
const CC0: usize = 0x540;

fn w(addr: usize, v: u32) {
    // SAFETY: a peripheral register of the nRF51.
    unsafe { write_volatile(addr as *mut u32, v) }
}

fn r(addr: usize) -> u32 {
    // SAFETY: a peripheral register of the nRF51.
    unsafe { read_volatile(addr as *const u32) }
}

pub struct Fw {
    last: u32,
    high: u64,
}

impl Fw {
    pub fn init() -> Self {
        w(TIMER0 + MODE, 0); // timer
        w(TIMER0 + BITMODE, 3); // 32 bits
        w(TIMER0 + PRESCALER, 0); // 16 MHz
        w(TIMER0 + TASKS_CLEAR, 1);
        w(TIMER0 + TASKS_START, 1);
        w(UART0 + ENABLE, 4);
        w(UART0 + TASKS_STARTTX, 1);
        w(UART0 + TASKS_STARTRX, 1);
        Fw { last: 0, high: 0 }
    }
}

impl firmware_sim::Board for Fw {
    fn print(&mut self, text: &str) {
        semihosting::print(text);
    }

    fn uart_write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            w(UART0 + EVENTS_TXDRDY, 0);
            w(UART0 + TXD, b as u32);
            while r(UART0 + EVENTS_TXDRDY) == 0 {}
        }
    }

    fn uart_read(&mut self, buf: &mut [u8]) -> usize {
        let mut n = 0;
        while n < buf.len() && r(UART0 + EVENTS_RXDRDY) != 0 {
            w(UART0 + EVENTS_RXDRDY, 0);
            buf[n] = r(UART0 + RXD) as u8;
            n += 1;
        }
        n
    }

    fn instructions(&mut self) -> Option<u64> {
        w(TIMER0 + TASKS_CAPTURE0, 1);
        let now = r(TIMER0 + CC0);
        if now < self.last {
            self.high += 1 << 32;
        }
        self.last = now;
        // 16 MHz against 1 ns per instruction under -icount shift=0: 62.5 instructions a tick.
        Some((self.high + now as u64) * 125 / 2)
    }

    fn stack_high_water(&mut self) -> Option<usize> {
        extern "C" {
            static _stack_start: u32;
            static _stack_end: u32;
        }
        let hi = &raw const _stack_start as usize;
        let lo = &raw const _stack_end as usize;
        Some(super::stack_high_water(lo, hi))
    }
}
