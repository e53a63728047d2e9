//! A minimal semihosting client (ARM `bkpt 0xab`, RISC-V `slli/ebreak/srai`): console output to
//! the host's stdout and exit with a code. QEMU needs `-semihosting-config enable=on`.

use core::sync::atomic::{AtomicUsize, Ordering};

const SYS_OPEN: usize = 0x01;
const SYS_WRITE: usize = 0x05;
const SYS_EXIT: usize = 0x18;
const SYS_EXIT_EXTENDED: usize = 0x20;
const ADP_STOPPED_APPLICATION_EXIT: usize = 0x20026;

#[cfg(target_arch = "arm")]
unsafe fn call(op: usize, arg: usize) -> usize {
    let r: usize;
    // SAFETY (caller): `arg` points to the parameter block `op` expects.
    unsafe {
        core::arch::asm!("bkpt #0xab", inout("r0") op => r, in("r1") arg, options(nostack, preserves_flags));
    }
    r
}

#[cfg(target_arch = "riscv32")]
#[inline(never)]
unsafe fn call(op: usize, arg: usize) -> usize {
    let r: usize;
    // The three instructions must be uncompressed and on one page: that is how the debugger
    // (here QEMU) tells a semihosting call from a breakpoint.
    // SAFETY (caller): `arg` points to the parameter block `op` expects.
    unsafe {
        core::arch::asm!(
            ".balign 16",
            ".option push",
            ".option norvc",
            "slli x0, x0, 0x1f",
            "ebreak",
            "srai x0, x0, 0x7",
            ".option pop",
            inout("a0") op => r,
            in("a1") arg,
            options(nostack, preserves_flags),
        );
    }
    r
}

/// The host's stdout (`:tt` opened for writing); 0 until opened.
static STDOUT: AtomicUsize = AtomicUsize::new(usize::MAX);

fn stdout() -> usize {
    let h = STDOUT.load(Ordering::Relaxed);
    if h != usize::MAX {
        return h;
    }
    let name = b":tt\0";
    // Mode 4 is "w": stdout (mode 8, "a", would be stderr).
    let block = [name.as_ptr() as usize, 4, name.len() - 1];
    // SAFETY: SYS_OPEN reads the three-word block and the name it points to.
    let h = unsafe { call(SYS_OPEN, block.as_ptr() as usize) };
    STDOUT.store(h, Ordering::Relaxed);
    h
}

/// Writes `text` to the host's stdout.
pub fn print(text: &str) {
    let block = [stdout(), text.as_ptr() as usize, text.len()];
    // SAFETY: SYS_WRITE reads the block and `text.len()` bytes of `text`.
    unsafe { call(SYS_WRITE, block.as_ptr() as usize) };
}

/// The host's stderr (`:tt` opened for appending), for defmt's frames; `usize::MAX` until
/// opened.
#[cfg(feature = "defmt")]
static STDERR: AtomicUsize = AtomicUsize::new(usize::MAX);

/// Writes `bytes` to the host's stderr (defmt's frames; the console stays on stdout).
#[cfg(feature = "defmt")]
pub fn write_stderr(bytes: &[u8]) {
    let mut h = STDERR.load(Ordering::Relaxed);
    if h == usize::MAX {
        let name = b":tt\0";
        // Mode 8 is "a": stderr.
        let block = [name.as_ptr() as usize, 8, name.len() - 1];
        // SAFETY: SYS_OPEN reads the three-word block and the name it points to.
        h = unsafe { call(SYS_OPEN, block.as_ptr() as usize) };
        STDERR.store(h, Ordering::Relaxed);
    }
    let block = [h, bytes.as_ptr() as usize, bytes.len()];
    // SAFETY: SYS_WRITE reads the block and `bytes.len()` bytes of `bytes`.
    unsafe { call(SYS_WRITE, block.as_ptr() as usize) };
}

/// Ends the QEMU run with exit status `code`.
pub fn exit(code: i32) -> ! {
    let block = [ADP_STOPPED_APPLICATION_EXIT, code as usize];
    // SAFETY: SYS_EXIT_EXTENDED reads the two-word block. QEMU exits; should it not support the
    // call, plain SYS_EXIT reports success or failure only.
    unsafe {
        call(SYS_EXIT_EXTENDED, block.as_ptr() as usize);
        let reason = if code == 0 {
            ADP_STOPPED_APPLICATION_EXIT
        } else {
            0x20024 // ADP_Stopped_InternalError
        };
        call(SYS_EXIT, reason);
    }
    loop {
        core::hint::spin_loop();
    }
}
