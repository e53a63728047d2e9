//! defmt's global logger (feature `defmt`) over semihosting: defmt's frames (rzCOBS, from
//! `defmt::Encoder`) go to the host's stderr, so that the console on stdout stays the text the
//! checks compare. Decode them with `defmt-print -e <the ELF>`.

use core::sync::atomic::{AtomicBool, Ordering};

#[defmt::global_logger]
struct Logger;

/// Held between `acquire` and `release`: single core, and nothing logs from an interrupt.
static TAKEN: AtomicBool = AtomicBool::new(false);
/// The frame encoder; only touched while `TAKEN` is held.
static mut ENCODER: defmt::Encoder = defmt::Encoder::new();

fn encoder() -> &'static mut defmt::Encoder {
    // SAFETY: called only between `acquire` and `release`, which `TAKEN` makes exclusive.
    unsafe { &mut *core::ptr::addr_of_mut!(ENCODER) }
}

// SAFETY: `acquire` refuses a second frame while one is open, so the encoder has one user.
unsafe impl defmt::Logger for Logger {
    fn acquire() {
        if TAKEN.swap(true, Ordering::Acquire) {
            panic!("defmt: a log inside a log");
        }
        encoder().start_frame(super::semihosting::write_stderr);
    }

    unsafe fn flush() {}

    unsafe fn release() {
        encoder().end_frame(super::semihosting::write_stderr);
        TAKEN.store(false, Ordering::Release);
    }

    unsafe fn write(bytes: &[u8]) {
        encoder().write(bytes, super::semihosting::write_stderr);
    }
}
