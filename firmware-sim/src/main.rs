//! The firmware binary. On a bare target (`target_os = "none"`) it is the firmware proper: the
//! runtime (cortex-m-rt or riscv-rt), the board drivers (`bare/`), [`firmware_sim::run`] in the
//! target's [`firmware_sim::FirmwareScalar`], and the exit code through semihosting.
//!
//! On the host, in either number type (`f32`, the default, or `fix32`):
//! - `firmware-sim [plan] [f32|fix32]` prints the reference plan's bytes (hex of the
//!   little-endian f32 bits, or of the raw Q16.16 integers) for comparison with a target run;
//! - `firmware-sim firmware [f32|fix32] [UART_FILE]` runs the firmware program (stdout, no UART
//!   traffic heard, no counters), writing the bytes it sends on the UART to `UART_FILE`.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

#[cfg(target_os = "none")]
mod bare;

#[cfg(not(target_os = "none"))]
fn main() {
    use firmware_sim::{Fix32, FwScalar};
    use std::io::Write;

    /// The firmware's board on the host: stdout console, UART bytes kept (for a file),
    /// nothing received.
    #[derive(Default)]
    struct HostBoard {
        uart: Vec<u8>,
    }

    impl firmware_sim::Board for HostBoard {
        fn print(&mut self, text: &str) {
            print!("{text}");
        }
        fn uart_write(&mut self, bytes: &[u8]) {
            self.uart.extend_from_slice(bytes);
        }
        fn uart_read(&mut self, _buf: &mut [u8]) -> usize {
            0
        }
        fn instructions(&mut self) -> Option<u64> {
            None
        }
        fn stack_high_water(&mut self) -> Option<usize> {
            None
        }
    }

    fn plan<S: FwScalar>() {
        let mut solver = firmware_sim::ReferenceSolver::<S>::new(firmware_sim::reference_config())
            .expect("valid reference config");
        firmware_sim::solve_reference(&mut solver).expect("finite reference input");
        let mut hex = String::new();
        firmware_sim::write_plan_hex(&mut hex, solver.plan(0)).expect("writing to a String");
        println!("{hex}");
    }

    fn firmware<S: FwScalar>(uart: Option<&str>) -> i32 {
        let mut board = HostBoard::default();
        // On the heap, as the firmware keeps it in a static.
        let mut agent = Box::new(firmware_sim::FirmwareAgent::<S>::unconfigured(
            dss_core::Unicycle,
        ));
        let code = firmware_sim::run::<S, _>(&mut board, &mut agent, "host", "host");
        std::io::stdout().flush().expect("stdout");
        if let Some(path) = uart {
            std::fs::write(path, &board.uart).expect("write the UART bytes");
        }
        code
    }

    fn usage() -> ! {
        eprintln!("usage: firmware-sim [plan] [f32|fix32] | firmware-sim firmware [f32|fix32] [UART_FILE]");
        std::process::exit(2);
    }

    let args: Vec<String> = std::env::args().skip(1).collect();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let fixed = |a: Option<&&str>| match a.copied() {
        None | Some("f32") => false,
        Some("fix32") => true,
        Some(_) => usage(),
    };
    match args.as_slice() {
        [] | ["plan"] | ["f32"] | ["plan", "f32"] => plan::<f32>(),
        ["fix32"] | ["plan", "fix32"] => plan::<Fix32>(),
        ["firmware", rest @ ..] if rest.len() <= 2 => {
            let uart = rest.get(1).copied();
            let code = if fixed(rest.first()) {
                firmware::<Fix32>(uart)
            } else {
                firmware::<f32>(uart)
            };
            std::process::exit(code)
        }
        _ => usage(),
    }
}
