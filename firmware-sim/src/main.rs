//! The firmware binary. On a bare target (`target_os = "none"`) it is the firmware proper: the
//! runtime (cortex-m-rt or riscv-rt), the board drivers (`bare/`), [`firmware_sim::run`], and
//! the exit code through semihosting. On the host it prints the reference plan's bytes
//! (little-endian f32, hex) for comparison with a target run; `firmware-sim firmware` runs the
//! firmware program on the host instead (stdout, no UART traffic heard, no counters).
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

#[cfg(target_os = "none")]
mod bare;

#[cfg(not(target_os = "none"))]
fn main() {
    use firmware_sim::{reference_config, solve_reference, write_plan_hex, ReferenceSolver};

    /// The firmware's board on the host: stdout console, UART bytes dropped, nothing received.
    struct HostBoard;

    impl firmware_sim::Board for HostBoard {
        fn print(&mut self, text: &str) {
            print!("{text}");
        }
        fn uart_write(&mut self, _bytes: &[u8]) {}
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

    match std::env::args().nth(1).as_deref() {
        None => {
            let mut solver =
                ReferenceSolver::new(reference_config()).expect("valid reference config");
            solve_reference(&mut solver).expect("finite reference input");
            let mut hex = String::new();
            write_plan_hex(&mut hex, solver.plan(0)).expect("writing to a String");
            println!("{hex}");
        }
        Some("firmware") => std::process::exit(firmware_sim::run(&mut HostBoard, "host", "host")),
        Some(_) => {
            eprintln!("usage: firmware-sim [firmware]");
            std::process::exit(2);
        }
    }
}
