//! The run's pictures, each as SVG and PNG: the trajectory picture (`trajectories.*`, like the
//! paper's Fig. 1: [`trajectories`]) and the summary figure (`summary.*`: separation,
//! completion, cost, ADMM residuals and compute time over the run: [`summary`]). Text is set
//! in the embedded font ([`font`]), colours come from one palette ([`palette`]).

pub mod font;
pub mod palette;
pub mod summary;
pub mod trajectories;

use crate::metrics::RunResult;
use crate::scenario::Scenario;
use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A drawing error as text.
pub(crate) fn err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

/// Writes `trajectories.svg`/`.png` and `summary.svg`/`.png` of `result` into `dir`.
pub fn draw(result: &RunResult, scenario: &Scenario, dir: &Path) -> Result<(), String> {
    font::register();
    let run = Run { result, scenario };
    both(&trajectories::Trajectories(run), dir)?;
    both(&summary::Summary(run), dir)
}

/// What a picture shows: a run's result and its scenario.
#[derive(Clone, Copy)]
pub struct Run<'a> {
    /// The result.
    pub result: &'a RunResult,
    /// The scenario it ran.
    pub scenario: &'a Scenario,
}

impl Run<'_> {
    /// Fills `root` white and writes the title line, the run's scenario, mode, optimizer and
    /// seed followed by `outcome`; returns the area below the title.
    fn titled<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        outcome: &str,
    ) -> Result<DrawingArea<DB, Shift>, String> {
        let r = self.result;
        root.fill(&WHITE).map_err(err)?;
        let title = format!(
            "{} · {} {} · seed {} · {outcome}",
            r.scenario, r.mode, r.optimizer, r.seed
        );
        root.titled(&title, text(20.0)).map_err(err)
    }
}

/// A picture drawn on any backend.
trait Picture {
    /// The file name without its extension.
    const NAME: &'static str;
    /// Width and height in pixels.
    const SIZE: (u32, u32);
    /// Draws the picture on `root`.
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// `picture` as `NAME.svg` and `NAME.png` in `dir`.
fn both<P: Picture>(picture: &P, dir: &Path) -> Result<(), String> {
    let svg = dir.join(format!("{}.svg", P::NAME));
    let root = SVGBackend::new(&svg, P::SIZE).into_drawing_area();
    picture.render(&root)?;
    root.present().map_err(err)?;
    let png = dir.join(format!("{}.png", P::NAME));
    let root = BitMapBackend::new(&png, P::SIZE).into_drawing_area();
    picture.render(&root)?;
    root.present().map_err(err)
}

/// The text style of `size` pixels in the embedded font.
pub(crate) fn text(size: f64) -> TextStyle<'static> {
    (font::FAMILY, size).into_font().color(&BLACK)
}

/// The style every chart's mesh shares: axes named `x` and `y`, tick labels of `labels` and
/// axis names of `names` pixels, faint light lines. The caller adds the rest and draws it.
pub(crate) fn mesh<'m, 'a, 'b, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    x: &str,
    y: &str,
    labels: f64,
    names: f64,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    mesh.x_desc(x)
        .y_desc(y)
        .label_style(text(labels))
        .axis_desc_style(text(names))
        .light_line_style(BLACK.mix(0.04))
}
