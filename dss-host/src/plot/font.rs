//! The one font of every picture: Liberation Sans Regular (SIL Open Font License 1.1, the
//! licence beside it in `assets/fonts/OFL.txt`), compiled into the program and registered with
//! plotters' `ab_glyph` text renderer under [`FAMILY`], so that no system font is looked up.

use plotters::style::{register_font, FontStyle};
use std::sync::Once;

/// The family name the pictures' text styles use.
pub const FAMILY: &str = "sans-serif";

/// The font file.
static LIBERATION_SANS: &[u8] = include_bytes!("../../assets/fonts/LiberationSans-Regular.ttf");

/// Registers the font (once per process; later calls do nothing).
pub fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The file is compiled in and parses (tested below): registration cannot fail.
        let _ = register_font(FAMILY, FontStyle::Normal, LIBERATION_SANS);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::style::{FontDesc, IntoFont};

    #[test]
    fn the_embedded_font_parses_and_measures_text() {
        register();
        let font: FontDesc = (FAMILY, 20.0).into_font();
        let (w, h) = font
            .box_size("dss 0.5 m")
            .expect("the embedded font lays text out");
        assert!(w > 40 && h > 10, "box {w} x {h}");
    }
}
