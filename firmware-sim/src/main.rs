//! Reference-problem firmware: on a bare target it solves the reference problem and parks; on
//! the host it prints the plan's bytes (little-endian f32, hex), for comparison with a target run.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

#[cfg(target_os = "none")]
mod bare {
    use core::panic::PanicInfo;
    use firmware_sim::{
        agent_tick, reference_agent, reference_config, solve_reference, ReferenceSolver,
        AGENT_MSG_CAPACITY,
    };

    #[panic_handler]
    fn panic(_info: &PanicInfo) -> ! {
        loop {}
    }

    /// Entry point for a link check (no runtime crate yet: nothing sets up the stack here).
    #[no_mangle]
    pub extern "C" fn _start() -> ! {
        if let Ok(mut solver) = ReferenceSolver::new(reference_config()) {
            let _ = solve_reference(&mut solver);
            core::hint::black_box(solver.plan(0));
        }
        if let Ok(mut agent) = reference_agent() {
            let mut frame = [0u8; dss_core::msg::max_encoded_len(AGENT_MSG_CAPACITY)];
            let _ = core::hint::black_box(agent_tick(&mut agent, 0, &mut frame));
        }
        loop {}
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    use firmware_sim::{reference_config, solve_reference, ReferenceSolver};
    let mut solver = ReferenceSolver::new(reference_config()).expect("valid reference config");
    solve_reference(&mut solver).expect("finite reference input");
    let mut hex = String::new();
    for u in solver.plan(0) {
        for v in u {
            for b in v.to_le_bytes() {
                hex.push_str(&format!("{b:02x}"));
            }
        }
    }
    println!("{hex}");
}
