//! The look every figure of the project shares, so that `heli-vehicle evaluate --out`'s
//! figures and `heli-gcs plot`'s flights read alike: text in the DejaVu Sans font compiled in
//! (plotters' `ab_glyph` backend; licence in `plot/assets/DejaVu-LICENSE.txt`), so figures
//! look the same on every machine whatever fonts it has; the three axis colours; the grid,
//! axis labels and legend style. What each figure shows (panels, traces, captions) stays
//! with its crate.

use plotters::chart::{ChartContext, MeshStyle, SeriesLabelPosition};
use plotters::coord::CoordTranslate;
use plotters::coord::ranged1d::Ranged;
use plotters::prelude::*;
use std::sync::OnceLock;

/// The font family every text uses (registered by [`register_font`]).
pub const FAMILY: &str = "sans-serif";

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The colours of the three axes or three signals, in ε, θ, ψ (v1, v2, u2) order.
pub const AXIS_COLORS: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
];

/// Register the compiled-in font as [`FAMILY`] with plotters (once; every later call
/// returns the first result).
pub fn register_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| "the built-in font does not parse".to_string())
    })
    .clone()
}

/// A chart's grid and axis labels in the shared style: time on x (`t [s]`), `y_desc` on y,
/// light grid lines. The caller adds what its figure needs (a y label formatter) and draws.
pub fn mesh<'m, 'a, 'b, X, Y, DB>(
    m: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    y_desc: &str,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged,
    Y: Ranged,
    DB: DrawingBackend,
{
    m.x_desc("t [s]")
        .y_desc(y_desc)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
}

/// A series' legend mark: a short line in its colour.
pub fn legend_mark(color: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
}

/// Draw the legend of `chart`'s labelled series, top right on a translucent white box.
pub fn draw_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .draw()
        .map_err(|e| e.to_string())
}
