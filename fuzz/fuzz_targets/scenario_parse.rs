//! `dss_host::scenario::Scenario::parse` of arbitrary text (invalid UTF-8 replaced by U+FFFD),
//! without the filesystem.
//!
//! Checked besides "never panics": an error names the file, and its line (when it has one)
//! lies within the text; a scenario that parses is one the simulator can run: one tick of it,
//! cut down to at most 3 agents (and the faults of those), 8 samples, 1 round and 1 iteration,
//! runs in both modes without
//! a panic (the simulator `expect`s a validated scenario to give valid agents and finite
//! states).
//!
//! Seeds: `corpus/scenario_parse/seed-*` (every shipped `scenarios/*.toml` and some bad files).

#![no_main]

use dss_host::scenario::{Mode, PerOptimizer, Scenario};
use dss_host::swarm::{run, RunOptions};
use libfuzzer_sys::fuzz_target;

const FILE: &str = "fuzz.toml";

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match Scenario::parse(FILE, &text) {
        Err(e) => {
            assert_eq!(e.file, FILE);
            if let Some(line) = e.line {
                assert!(line >= 1 && line <= text.lines().count().max(1) + 1, "{e}");
            }
            let shown = e.to_string();
            assert!(shown.starts_with(FILE), "{shown}");
        }
        Ok(mut s) => {
            s.ticks = 1;
            s.samples = s.samples.min(8);
            s.admm_rounds = PerOptimizer::all(1);
            s.ss_iterations = 1;
            s.centralized_iterations = PerOptimizer::all(1);
            s.agents.truncate(3);
            // The scenario was validated with all its agents: faults of the agents cut off
            // go with them (the simulator indexes its agents by a fault's agent).
            s.faults.retain(|f| f.agent < s.agents.len());
            for mode in [Mode::Distributed, Mode::Centralized] {
                let options = RunOptions {
                    mode,
                    optimizer: s.optimizer,
                    seed: 1,
                    threads: 1,
                };
                let r = run(&s, &options, &|_, _| {});
                assert_eq!(r.agents, s.agents.len());
            }
        }
    }
});
