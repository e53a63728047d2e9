//! What the firmware prints: text through the board's console, fixed-decimal numbers, the
//! plan's bytes.

use crate::board::Board;
use crate::scalar::FwScalar;
use core::fmt::{self, Write};

/// Appends the plan's bytes ([`FwScalar::le_bytes`], lower-case hex) to `out`: the line the
/// host binary prints and the firmware prints after `plan `.
pub fn write_plan_hex<W: Write, S: FwScalar>(out: &mut W, plan: &[[S; 2]]) -> fmt::Result {
    for u in plan {
        for v in u {
            for b in v.le_bytes() {
                write!(out, "{b:02x}")?;
            }
        }
    }
    Ok(())
}

/// Formats into a small buffer and hands it to [`Board::print`] in chunks.
pub(crate) struct Console<'a, B: Board> {
    board: &'a mut B,
    buf: [u8; 96],
    len: usize,
}

impl<'a, B: Board> Console<'a, B> {
    pub(crate) fn new(board: &'a mut B) -> Self {
        Console {
            board,
            buf: [0; 96],
            len: 0,
        }
    }

    pub(crate) fn flush(&mut self) {
        // Only whole UTF-8 strings are ever copied in, and only ASCII is printed.
        if let Ok(s) = core::str::from_utf8(&self.buf[..self.len]) {
            self.board.print(s);
        }
        self.len = 0;
    }
}

impl<B: Board> Write for Console<'_, B> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for chunk in s.as_bytes().chunks(self.buf.len()) {
            if self.len + chunk.len() > self.buf.len() {
                self.flush();
            }
            self.buf[self.len..self.len + chunk.len()].copy_from_slice(chunk);
            self.len += chunk.len();
        }
        Ok(())
    }
}

pub(crate) fn say<B: Board>(board: &mut B, args: fmt::Arguments) {
    let mut console = Console::new(board);
    let _ = console.write_fmt(args);
    console.flush();
}

/// A value printed with 4 fixed decimals ([`FwScalar::ten_thousandths`]), without `core`'s
/// float formatting: the same text on every target, and small.
pub struct Fixed<S>(pub S);

impl<S: FwScalar> fmt::Display for Fixed<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Some(r) = self.0.ten_thousandths() else {
            return f.write_str("nan");
        };
        let sign = if r < 0 { "-" } else { "" };
        let a = r.unsigned_abs();
        write!(f, "{sign}{}.{:04}", a / 10000, a % 10000)
    }
}
