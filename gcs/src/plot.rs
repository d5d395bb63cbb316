//! `heli-gcs plot`: a recorded flight drawn like the paper's figures — each angle against its
//! reference, the tracking errors, the rotor forces and the control signals — as PNG or SVG.
//!
//! The font, colours, grid and legend are the ones every figure of the project shares
//! ([`heli_plot`]), so these read like `heli-vehicle evaluate`'s.

use std::path::Path;

use heli_plot::{AXIS_COLORS as THREE, FAMILY};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::series::Row;

const MEASURED: RGBColor = RGBColor(31, 119, 180);
const REFERENCE: RGBColor = RGBColor(214, 39, 40);

/// Why a plot could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output name has no usable extension.
    #[error("{0}: the output must end in .png or .svg")]
    Format(String),
    /// Nothing to plot.
    #[error("the log has no ATTITUDE of vehicle {0}: nothing to plot")]
    Empty(u8),
    /// Drawing or writing failed.
    #[error("{path}: {message}")]
    Draw {
        /// The output file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

struct Trace {
    label: &'static str,
    color: RGBColor,
    reference: bool,
    points: Vec<(f64, f64)>,
}

fn trace(
    rows: &[Row],
    label: &'static str,
    color: RGBColor,
    reference: bool,
    f: impl Fn(&Row) -> f64,
) -> Trace {
    Trace {
        label,
        color,
        reference,
        points: rows
            .iter()
            .map(|r| (r.t, f(r)))
            .filter(|p| p.1.is_finite())
            .collect(),
    }
}

fn bounds(traces: &[Trace]) -> (f64, f64) {
    let (lo, hi) = traces
        .iter()
        .flat_map(|t| t.points.iter().map(|p| p.1))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    unit: &str,
    x: (f64, f64),
    traces: &[Trace],
) -> Result<(), String> {
    let (y0, y1) = bounds(traces);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FAMILY, 20))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(x.0..x.1, y0..y1)
        .map_err(|e| e.to_string())?;
    heli_plot::mesh(&mut chart.configure_mesh(), unit)
        .draw()
        .map_err(|e| e.to_string())?;
    for tr in traces {
        let color = tr.color;
        // References thinner on top of the measured line, so both stay visible where
        // they coincide.
        let style = color.stroke_width(if tr.reference { 1 } else { 2 });
        let series = chart.draw_series(LineSeries::new(tr.points.iter().copied(), style));
        series
            .map_err(|e| e.to_string())?
            .label(tr.label)
            .legend(heli_plot::legend_mark(color));
    }
    heli_plot::draw_legend(&mut chart)
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    rows: &[Row],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let body = root
        .titled(title, (FAMILY, 24))
        .map_err(|e| e.to_string())?;
    let areas = body.split_evenly((3, 2));
    let t0 = rows.first().map_or(0.0, |r| r.t);
    let t1 = rows.last().map_or(1.0, |r| r.t).max(t0 + 1e-3);
    let x = (t0, t1);
    let angle = |k: usize, name: &'static str, refname: &'static str| {
        vec![
            trace(rows, name, MEASURED, false, move |r| r.angles[k]),
            trace(rows, refname, REFERENCE, true, move |r| r.references[k]),
        ]
    };
    panel(
        &areas[0],
        "Elevation ε vs reference",
        "deg",
        x,
        &angle(0, "ε", "ε*"),
    )?;
    panel(
        &areas[1],
        "Travel ψ vs reference",
        "deg",
        x,
        &angle(2, "ψ", "ψ*"),
    )?;
    panel(
        &areas[2],
        "Pitch θ vs command",
        "deg",
        x,
        &angle(1, "θ", "θ*"),
    )?;
    let errors: Vec<Trace> = ["e_ε", "e_θ", "e_ψ"]
        .iter()
        .enumerate()
        .map(|(k, n)| trace(rows, n, THREE[k], false, move |r| r.errors[k]))
        .collect();
    panel(&areas[3], "Tracking errors", "deg", x, &errors)?;
    let rotors = vec![
        trace(rows, "F_f front", THREE[0], false, |r| r.rotors[0]),
        trace(rows, "F_b back", THREE[1], false, |r| r.rotors[1]),
    ];
    panel(&areas[4], "Rotor forces", "N", x, &rotors)?;
    let inputs: Vec<Trace> = ["v1", "v2", "u2"]
        .iter()
        .enumerate()
        .map(|(k, n)| trace(rows, n, THREE[k], false, move |r| r.inputs[k]))
        .collect();
    panel(&areas[5], "Control signals", "N", x, &inputs)?;
    root.present().map_err(|e| e.to_string())
}

/// Plot `rows` of vehicle `sysid` into `out` (.png or .svg).
pub fn plot(rows: &[Row], sysid: u8, source: &str, out: &Path) -> Result<(), PlotError> {
    if rows.is_empty() {
        return Err(PlotError::Empty(sysid));
    }
    let fail = |message: String| PlotError::Draw {
        path: out.display().to_string(),
        message,
    };
    heli_plot::register_font().map_err(fail)?;
    let title = format!("Vehicle {sysid} — {source}");
    let size = (1600, 1200);
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => draw(
            BitMapBackend::new(out, size).into_drawing_area(),
            &title,
            rows,
        ),
        Some("svg") => draw(SVGBackend::new(out, size).into_drawing_area(), &title, rows),
        _ => return Err(PlotError::Format(out.display().to_string())),
    }
    .map_err(fail)
}
