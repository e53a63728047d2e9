//! A run's output files: `results.json`, `trajectories.csv`, the telemetry (`timeseries.csv`,
//! `residuals.csv`), the trajectory picture and the summary figure, the replay.

use crate::metrics::RunResult;
use crate::scenario::Scenario;
use std::io::Write;
use std::path::Path;

impl RunResult {
    /// `results.json`, `trajectories.csv`, `timeseries.csv`, `residuals.csv`,
    /// `trajectories.svg`/`.png`, `summary.svg`/`.png` and `replay.html` in `dir`.
    pub fn write(&self, scenario: &Scenario, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let json = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(dir.join("results.json"), json + "\n")?;
        let mut csv = std::io::BufWriter::new(std::fs::File::create(dir.join("trajectories.csv"))?);
        writeln!(csv, "agent,tick,x,y,z")?;
        for (a, traj) in self.trajectories.iter().enumerate() {
            for (t, p) in traj.iter().enumerate() {
                let [x, y, z] = p.map(crate::telemetry::number_text);
                writeln!(csv, "{a},{t},{x},{y},{z}")?;
            }
        }
        csv.flush()?;
        let mut ts = std::io::BufWriter::new(std::fs::File::create(dir.join("timeseries.csv"))?);
        crate::telemetry::write_timeseries(self, scenario.system, &mut ts)?;
        ts.flush()?;
        let mut res = std::io::BufWriter::new(std::fs::File::create(dir.join("residuals.csv"))?);
        crate::telemetry::write_residuals(self, &mut res)?;
        res.flush()?;
        crate::replay::write(self, scenario, dir)?;
        crate::plot::draw(self, scenario, dir).map_err(std::io::Error::other)
    }
}
