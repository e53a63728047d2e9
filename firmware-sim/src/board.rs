//! What the firmware needs from its board, and the measurements it takes with it.

use crate::console::say;

/// What the firmware needs from its board.
pub trait Board {
    /// Writes text to the console (semihosting on the targets, stdout on the host).
    fn print(&mut self, text: &str);
    /// Writes bytes to the radio link's UART (blocking).
    fn uart_write(&mut self, bytes: &[u8]);
    /// Reads the bytes the UART has received, without waiting; returns how many.
    fn uart_read(&mut self, buf: &mut [u8]) -> usize;
    /// Waits (sleeping if the board can) until the UART may have received a byte; returns at
    /// once if it holds one. May return early. Default: returns at once (the caller polls).
    fn uart_wait(&mut self) {}
    /// Instructions executed so far (under QEMU `-icount shift=0`, virtual time in ns is the
    /// instruction count), or `None` without a counter.
    fn instructions(&mut self) -> Option<u64>;
    /// Deepest stack use in bytes since the stack was last painted (at reset, or by
    /// [`Board::repaint_stack`]), found by scanning for the paint; `None` if unknown.
    fn stack_high_water(&mut self) -> Option<usize>;
    /// Paints the free stack again (below the current stack pointer), so that the next
    /// [`Board::stack_high_water`] measures the phase that follows.
    fn repaint_stack(&mut self) {}
}

/// The deepest stack use over the phases measured so far.
pub(crate) struct StackPeak(pub(crate) Option<usize>);

impl StackPeak {
    /// Prints phase `name`'s stack high-water mark, keeps the peak, repaints for the next phase.
    pub(crate) fn phase<B: Board>(&mut self, board: &mut B, name: &str) {
        if let Some(bytes) = board.stack_high_water() {
            say(
                board,
                format_args!("measure stack-high-water-{name} {bytes}\n"),
            );
            self.0 = Some(self.0.map_or(bytes, |p| p.max(bytes)));
            board.repaint_stack();
        }
    }
}

/// Counts instructions over the parts of a tick that the agent does (not the phantoms).
#[derive(Default)]
pub(crate) struct Meter {
    pub(crate) total: u64,
    since: Option<u64>,
}

impl Meter {
    pub(crate) fn start<B: Board>(&mut self, board: &mut B) {
        self.since = board.instructions();
    }

    pub(crate) fn stop<B: Board>(&mut self, board: &mut B) {
        if let (Some(a), Some(b)) = (self.since.take(), board.instructions()) {
            self.total += b.wrapping_sub(a);
        }
    }
}
