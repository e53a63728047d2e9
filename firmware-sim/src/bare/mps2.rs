//! QEMU mps2-an386 (Cortex-M4F) and mps2-an385 (Cortex-M3, running thumbv6m code): CMSDK APB
//! UART0 for the link, SysTick (24 bits, wraps counted in its exception) as the counter.

use super::semihosting;
use core::ptr::{read_volatile, write_volatile};
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::{syst::SystClkSource, SCB, SYST};
use cortex_m_rt::exception;

#[cfg(board = "an386")]
pub const MACHINE: &str = "mps2-an386";
#[cfg(board = "an385")]
pub const MACHINE: &str = "mps2-an385";

/// The MPS2 FPGA images clock the CPU (and SysTick's processor clock) at 25 MHz. Under
/// `-icount shift=0` one instruction takes 1 ns of virtual time: 40 instructions per tick.
const INSTRUCTIONS_PER_SYSTICK: u64 = 1_000_000_000 / 25_000_000;

const UART0: usize = 0x4000_4000;
const DATA: usize = 0x000;
const STATE: usize = 0x004;
const CTRL: usize = 0x008;
const BAUDDIV: usize = 0x010;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const INTSTATUS: usize = 0x00c;
const CTRL_RX_INTERRUPT: u32 = 1 << 2;
/// UART0's RX interrupt line on the MPS2 images: IRQ 0.
const NVIC_ISER0: usize = 0xe000_e100;
const NVIC_ICPR0: usize = 0xe000_e280;

fn reg(offset: usize) -> *mut u32 {
    (UART0 + offset) as *mut u32
}

const RELOAD: u32 = 0x00ff_ffff;
static WRAPS: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    // The only writer; plain load and store (thumbv6m has no atomic read-modify-write).
    WRAPS.store(WRAPS.load(Ordering::Relaxed) + 1, Ordering::Relaxed);
}

pub struct Fw {
    _syst: SYST,
    /// Whether `uart_wait` has set up the RX interrupt (and masked interrupts).
    rx_wake: bool,
}

impl Fw {
    pub fn init() -> Self {
        let p = cortex_m::Peripherals::take().expect("peripherals taken once");
        let mut syst = p.SYST;
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        // SAFETY: UART0 registers of the MPS2 images; 8N1 at 25 MHz / 217 (115200 baud).
        unsafe {
            write_volatile(reg(BAUDDIV), 217);
            write_volatile(reg(CTRL), 0b11); // TX and RX enabled, no interrupts
        }
        // The first read after enabling is 0, before the counter loads RELOAD: wait for it.
        while SYST::get_current() == 0 {}
        Fw {
            _syst: syst,
            rx_wake: false,
        }
    }

    fn systicks() -> u64 {
        loop {
            let w1 = WRAPS.load(Ordering::Relaxed);
            let v = SYST::get_current();
            let pending = SCB::is_pendst_pending();
            let w2 = WRAPS.load(Ordering::Relaxed);
            if w1 != w2 {
                continue;
            }
            // Wrapped, handler not run yet: the value is just after a reload.
            let w = w1 as u64 + u64::from(pending && v > RELOAD / 2);
            return w * (RELOAD as u64 + 1) + (RELOAD - v) as u64;
        }
    }
}

impl firmware_sim::Board for Fw {
    fn print(&mut self, text: &str) {
        semihosting::print(text);
    }

    fn uart_write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            // SAFETY: UART0 registers.
            unsafe {
                while read_volatile(reg(STATE)) & STATE_TX_FULL != 0 {}
                write_volatile(reg(DATA), b as u32);
            }
        }
    }

    fn uart_read(&mut self, buf: &mut [u8]) -> usize {
        let mut n = 0;
        // SAFETY: UART0 registers.
        while n < buf.len() && unsafe { read_volatile(reg(STATE)) } & STATE_RX_FULL != 0 {
            buf[n] = unsafe { read_volatile(reg(DATA)) } as u8;
            n += 1;
        }
        n
    }

    fn uart_wait(&mut self) {
        // Sleeps in WFI until the UART's RX interrupt is pending. Interrupts are masked
        // (PRIMASK): a pending interrupt ends WFI without running a handler, so a byte that
        // arrives between the check and WFI is not missed. Under QEMU a sleeping CPU leaves
        // the host's core to the other agents and to the thread that delivers the bytes.
        // SAFETY: UART0 and NVIC registers; masking interrupts stops the SysTick count, which
        // the swarm agent does not use.
        unsafe {
            if !self.rx_wake {
                cortex_m::interrupt::disable();
                write_volatile(reg(CTRL), read_volatile(reg(CTRL)) | CTRL_RX_INTERRUPT);
                write_volatile(NVIC_ISER0 as *mut u32, 1);
                self.rx_wake = true;
            }
            write_volatile(reg(INTSTATUS), STATE_RX_FULL);
            write_volatile(NVIC_ICPR0 as *mut u32, 1);
            if read_volatile(reg(STATE)) & STATE_RX_FULL == 0 {
                cortex_m::asm::wfi();
            }
        }
    }

    fn instructions(&mut self) -> Option<u64> {
        Some(Self::systicks() * INSTRUCTIONS_PER_SYSTICK)
    }

    fn stack_high_water(&mut self) -> Option<usize> {
        let (lo, hi) = stack_bounds();
        Some(super::stack_high_water(lo, hi))
    }

    fn repaint_stack(&mut self) {
        super::paint_stack(stack_bounds().0);
    }
}

/// The stack region: from the end of the statics (`_stack_end`) to `_stack_start`.
pub fn stack_bounds() -> (usize, usize) {
    extern "C" {
        static _stack_start: u32;
        static _stack_end: u32;
    }
    (
        &raw const _stack_end as usize,
        &raw const _stack_start as usize,
    )
}
