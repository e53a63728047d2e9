//! `dss bench`: the scaling benchmark of the distributed swarm on rings of agents.

use super::Failure;
use crate::scenario::{AgentSpec, Mode, RunOptions, Scenario};
use std::time::Instant;

/// Times the distributed swarm on rings of agents over thread counts.
///
/// Scaling benchmark: per-tick wall time, sample-steps/s and the speed-up over the first
/// thread count of the distributed swarm for N = 8, 16, 32, 64 agents on 1 and 2 threads
/// (--agents, --threads to change them).
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Agent counts.
    #[arg(long, num_args = 1.., default_values_t = [8, 16, 32, 64])]
    pub agents: Vec<usize>,
    /// Ticks per measurement.
    #[arg(long, default_value_t = 3)]
    pub ticks: u32,
    /// Thread counts to time, each 1 to 256, e.g. `1,2,4`; the speed-up is over the first.
    #[arg(long, value_delimiter = ',', default_values_t = [1, 2], value_parser = super::threads_arg)]
    pub threads: Vec<usize>,
}

impl BenchArgs {
    /// Times the ring of each agent count on each thread count and prints a markdown table.
    pub fn execute(self) -> Result<(), Failure> {
        let first = self.threads.first().copied().unwrap_or(1);
        println!(
            "| agents | threads | wall time per tick (ms) | sample-steps/s | speed-up vs {first} thread(s) |"
        );
        println!("|---|---|---|---|---|");
        for &n in &self.agents {
            let scn = ring_scenario(n, self.ticks);
            let mut per_tick = vec![0.0f64; self.threads.len()];
            for (k, &threads) in self.threads.iter().enumerate() {
                let options = RunOptions {
                    mode: Mode::Distributed,
                    optimizer: scn.optimizer,
                    seed: 1,
                    threads,
                };
                let start = Instant::now();
                let _ = crate::swarm::run(&scn, &options, &|_, _| {});
                per_tick[k] = start.elapsed().as_secs_f64() / self.ticks as f64;
            }
            // Sample-steps of the own block per tick (copies add more blocks per sample-step).
            let steps = (n
                * scn.admm_rounds.get(scn.optimizer)
                * scn.ss_iterations
                * scn.samples
                * scn.horizon) as f64;
            for (k, &threads) in self.threads.iter().enumerate() {
                let speedup = if k > 0 {
                    format!("{:.2}", per_tick[0] / per_tick[k])
                } else {
                    String::new()
                };
                println!(
                    "| {n} | {threads} | {:.1} | {:.3e} | {speedup} |",
                    per_tick[k] * 1e3,
                    steps / per_tick[k]
                );
            }
        }
        Ok(())
    }
}

/// Agents on a ring swapping to the antipodes, sized to `n`, for the scaling benchmark.
fn ring_scenario(n: usize, ticks: u32) -> Scenario {
    let mut scn = Scenario::quick_default();
    scn.name = format!("bench-ring-{n}");
    scn.ticks = ticks;
    scn.obstacles.clear();
    let radius = 0.25 * n as f64 / std::f64::consts::PI + 1.0;
    scn.agents = (0..n)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let (x, y) = (radius * a.cos(), radius * a.sin());
            let th = (-y).atan2(-x);
            AgentSpec {
                start: vec![x, y, th],
                goal: vec![-x, -y, th],
            }
        })
        .collect();
    scn
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{parse, Cli};
    use clap::CommandFactory;

    #[test]
    fn thread_counts() {
        let a: BenchArgs = parse("dss bench");
        assert_eq!(
            (a.agents, a.ticks, a.threads),
            (vec![8, 16, 32, 64], 3, vec![1, 2])
        );
        let a: BenchArgs = parse("dss bench --threads 1,2,4 --agents 8");
        assert_eq!((a.agents, a.threads), (vec![8], vec![1, 2, 4]));
        for bad in ["0", "257", "x"] {
            let line = format!("dss bench --threads 1,{bad}");
            assert!(
                Cli::command()
                    .try_get_matches_from(line.split(' '))
                    .is_err(),
                "{bad}"
            );
        }
    }

    #[test]
    fn the_ring_swaps_every_agent_to_its_antipode() {
        let scn = ring_scenario(8, 3);
        assert_eq!(
            (scn.name.as_str(), scn.ticks, scn.agents.len()),
            ("bench-ring-8", 3, 8)
        );
        assert!(scn.obstacles.is_empty());
        for a in &scn.agents {
            assert!((a.start[0] + a.goal[0]).abs() < 1e-12);
            assert!((a.start[1] + a.goal[1]).abs() < 1e-12);
        }
    }
}
