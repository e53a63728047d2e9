//! The agent's byte link: COBS frames over the board's UART.

use crate::agent::{variant::MSG_N, FRAME_CAP};
use crate::board::Board;
use crate::program::Failure;
use dss_core::msg::{self, CobsAccumulator, CobsFeed, Message};
use dss_core::Inbox;

/// The agent's side of the byte link: COBS frames out, a [`CobsAccumulator`] in, and what went
/// through it. [`Port::on`] joins it to a board as the agent's [`dss_core::Link`].
pub struct Port {
    acc: CobsAccumulator<FRAME_CAP>,
    tx: [u8; FRAME_CAP],
    /// Bytes written to the UART.
    pub tx_bytes: u32,
    /// Frames written to the UART.
    pub tx_frames: u32,
    /// Frames received and accepted by the agent.
    pub rx_frames: u32,
    /// Frames received and refused (bad COBS, CRC, decoding, or the agent's inbox checks).
    pub rx_rejected: u32,
}

impl Default for Port {
    fn default() -> Self {
        Self::new()
    }
}

impl Port {
    /// An idle port.
    pub const fn new() -> Self {
        Port {
            acc: CobsAccumulator::new(),
            tx: [0; FRAME_CAP],
            tx_bytes: 0,
            tx_frames: 0,
            rx_frames: 0,
            rx_rejected: 0,
        }
    }

    /// This port on `board`'s UART: the agent's link for a tick.
    pub fn on<'a, B: Board>(&'a mut self, board: &'a mut B) -> UartLink<'a, B> {
        UartLink { port: self, board }
    }

    /// Feeds received bytes: each complete frame is decoded and handed to the agent.
    pub fn feed<I: Inbox>(&mut self, agent: &mut I, mut bytes: &[u8]) {
        loop {
            match self.acc.feed(bytes) {
                CobsFeed::Consumed => return,
                CobsFeed::Frame { frame, remaining } => {
                    match msg::decode::<MSG_N>(frame) {
                        Ok(m) if agent.receive(&m).is_ok() => self.rx_frames += 1,
                        _ => self.rx_rejected += 1,
                    }
                    bytes = remaining;
                }
                CobsFeed::Error { remaining, .. } => {
                    self.rx_rejected += 1;
                    bytes = remaining;
                }
            }
        }
    }
}

/// A [`Port`] on a board's UART: every message COBS-framed onto the UART, every byte the UART
/// received fed into the agent when the tick drains its link.
pub struct UartLink<'a, B: Board> {
    /// The port's state and counters.
    pub port: &'a mut Port,
    /// The board whose UART carries the bytes.
    pub board: &'a mut B,
}

impl<B: Board> dss_core::Link<MSG_N> for UartLink<'_, B> {
    type Error = Failure;

    /// Encodes `msg` (postcard, CRC, COBS, delimiter) and writes it to the UART.
    fn send(&mut self, msg: &Message<MSG_N>) -> Result<(), Failure> {
        let port = &mut *self.port;
        let n = msg::encode_cobs(msg, &mut port.tx).map_err(|_| Failure("encode"))?;
        self.board.uart_write(&port.tx[..n]);
        port.tx_bytes += n as u32;
        port.tx_frames += 1;
        Ok(())
    }

    /// Drains the UART into the accumulator and the agent, without waiting.
    fn drain<I: Inbox>(&mut self, agent: &mut I) -> Result<(), Failure> {
        let mut buf = [0u8; 32];
        loop {
            let n = self.board.uart_read(&mut buf);
            if n == 0 {
                return Ok(());
            }
            self.port.feed(agent, &buf[..n]);
        }
    }
}
