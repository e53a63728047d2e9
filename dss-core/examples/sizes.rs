//! Prints the memory footprint of solver workspaces (`cargo run -p dss-core --example sizes`).
use core::mem::size_of;
use dss_core::{Agent, Mpc, Solver, Unicycle};

fn main() {
    println!(
        "Solver<f32, NU=2, B=1, H=30, M=1024> (unicycle, paper size): {} bytes",
        size_of::<Solver<f32, 2, 1, 30, 1024>>()
    );
    println!(
        "Solver<f32, NU=4, B=1, H=30, M=1024> (quadcopter): {} bytes",
        size_of::<Solver<f32, 4, 1, 30, 1024>>()
    );
    println!(
        "Solver<f32, NU=2, B=1, H=20, M=64>: {} bytes",
        size_of::<Solver<f32, 2, 1, 20, 64>>()
    );
    println!(
        "Mpc<f32, Unicycle, 8 obstacles, H=30, M=1024>: {} bytes",
        size_of::<Mpc<f32, Unicycle, 3, 2, 8, 30, 1024>>()
    );
    println!(
        "Agent<f32, Unicycle, 8 obstacles, K=8 neighbours, H=30, M=1024>: {} bytes",
        size_of::<Agent<f32, Unicycle, 3, 2, 8, 9, 30, 1024>>()
    );
    println!(
        "Agent<f32, Unicycle, 8 obstacles, K=4 neighbours, H=20, M=64>: {} bytes",
        size_of::<Agent<f32, Unicycle, 3, 2, 8, 5, 20, 64>>()
    );
}
