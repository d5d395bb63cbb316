//! PNG figures of recorded runs, laid out like the paper's: tracking errors and control
//! signals of one run (Figures 4, 6, 7), the adapted fuzzy weights per axis (Figure 5), and
//! all controllers side by side (Figure 8).
//!
//! The font, axis colours, grid and legend are the ones every figure of the project shares
//! ([`heli_plot`]: DejaVu Sans compiled in, so figures look the same on every machine).

use super::run::Sample;
use heli_plot::{AXIS_COLORS, FAMILY};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Why a figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    /// The file being written.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// One line of a panel.
#[derive(Debug, Clone)]
pub struct Trace {
    /// Legend text.
    pub label: String,
    /// One value per sample time.
    pub values: Vec<f64>,
    /// Line colour.
    pub color: RGBColor,
}

/// Distinct colours for the weights of one axis (tab10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Smallest and largest finite value of the traces, padded by 5 %; a flat or empty set
/// gets a small symmetric range so the axis can still be drawn.
fn y_range(traces: &[Trace]) -> (f64, f64) {
    let finite = traces
        .iter()
        .flat_map(|t| t.values.iter().copied())
        .filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if lo > hi {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let pad = (lo.abs() * 0.1).max(1e-6);
        return (lo - pad, hi + pad);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// A y tick label with as many decimals as the axis span needs (about 8 ticks).
fn tick(v: f64, span: f64) -> String {
    if !(1e-4..1e5).contains(&span) {
        return format!("{v:.2e}");
    }
    let decimals = (-(span / 8.0).log10().floor()).max(0.0) as usize;
    // Avoid "-0.000" for values that are zero up to rounding.
    let v = if v.abs() < span * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// Draw one chart of `traces` against `t` into `area`.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    t: &[f64],
    traces: &[Trace],
) -> Result<(), String> {
    let x_end = t.last().copied().unwrap_or(1.0).max(1e-6);
    let (y0, y1) = y_range(traces);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FAMILY, 18))
        .margin(8)
        .x_label_area_size(34)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..x_end, y0..y1)
        .map_err(|e| e.to_string())?;
    heli_plot::mesh(&mut chart.configure_mesh(), y_desc)
        .y_label_formatter(&|v| tick(*v, y1 - y0))
        .draw()
        .map_err(|e| e.to_string())?;
    for tr in traces {
        let color = tr.color;
        // NaN points would draw garbage lines: a non-finite value ends the trace.
        let points: Vec<(f64, f64)> = t
            .iter()
            .zip(&tr.values)
            .map(|(&x, &y)| (x, y))
            .take_while(|p| p.1.is_finite())
            .collect();
        // One path per segment: plotters joins a wide polyline with miters, which shoot
        // far outside the chart at the sharp corners of saturated or chattering signals.
        let segments = points
            .windows(2)
            .map(move |w| PathElement::new(vec![w[0], w[1]], color.stroke_width(2)));
        chart
            .draw_series(segments)
            .map_err(|e| e.to_string())?
            .label(tr.label.clone())
            .legend(heli_plot::legend_mark(color));
    }
    heli_plot::draw_legend(&mut chart)
}

fn times(samples: &[Sample]) -> Vec<f64> {
    samples.iter().map(|s| s.t).collect()
}

/// The tracking errors e_ε, e_θ, e_ψ of a run (Figure 4a).
pub fn error_traces(samples: &[Sample]) -> Vec<Trace> {
    ["e_ε (elevation)", "e_θ (pitch)", "e_ψ (travel)"]
        .iter()
        .enumerate()
        .map(|(k, name)| Trace {
            label: name.to_string(),
            values: samples.iter().map(|s| s.errors[k]).collect(),
            color: AXIS_COLORS[k],
        })
        .collect()
}

/// The control signals v1, v2, u2 of a run (Figure 4b).
pub fn control_traces(samples: &[Sample]) -> Vec<Trace> {
    ["v1", "v2", "u2"]
        .iter()
        .enumerate()
        .map(|(k, name)| Trace {
            label: name.to_string(),
            values: samples.iter().map(|s| s.controls[k]).collect(),
            color: AXIS_COLORS[k],
        })
        .collect()
}

/// The adapted weights split per axis by the controller's own counts `axes` (ε, θ, ψ, the
/// order of `Controller::weights`; an axis without weights gets no group), or one group when
/// the counts do not add up to the samples' weights. Empty when the controller adapts nothing.
pub fn weight_groups(samples: &[Sample], axes: [usize; 3]) -> Vec<(String, Vec<Trace>)> {
    let n = samples.first().map_or(0, |s| s.weights.len());
    if n == 0 {
        return Vec::new();
    }
    const NAMES: [&str; 3] = [
        "elevation ε (roll) weights",
        "pitch θ weights",
        "travel ψ (yaw) weights",
    ];
    let groups: Vec<(&str, usize, usize)> = if axes.iter().sum::<usize>() == n {
        let starts = [0, axes[0], axes[0] + axes[1]];
        (0..3)
            .filter(|&g| axes[g] > 0)
            .map(|g| (NAMES[g], starts[g], axes[g]))
            .collect()
    } else {
        vec![("adapted parameters", 0, n)]
    };
    groups
        .into_iter()
        .map(|(name, start, len)| {
            let traces = (0..len)
                .map(|i| Trace {
                    label: format!("W{}", i + 1),
                    values: samples
                        .iter()
                        .map(|s| s.weights.get(start + i).copied().unwrap_or(f64::NAN))
                        .collect(),
                    color: PALETTE[i % PALETTE.len()],
                })
                .collect();
            (name.to_string(), traces)
        })
        .collect()
}

fn fail(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError {
        path: path.display().to_string(),
        message,
    }
}

/// Draw a grid of panels (`cells[row][col]`) under a title and write it as PNG.
fn grid(
    path: &Path,
    title: &str,
    size: (u32, u32),
    cells: &[Vec<(String, String, Vec<Trace>)>],
    t: &[f64],
) -> Result<(), PlotError> {
    heli_plot::register_font().map_err(fail(path))?;
    let rows = cells.len();
    let cols = cells.iter().map(Vec::len).max().unwrap_or(0);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    let draw = || -> Result<(), String> {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let body = root
            .titled(title, (FAMILY, 22))
            .map_err(|e| e.to_string())?;
        let areas = body.split_evenly((rows.max(1), cols.max(1)));
        for (r, row) in cells.iter().enumerate() {
            for (c, (caption, y_desc, traces)) in row.iter().enumerate() {
                panel(&areas[r * cols + c], caption, y_desc, t, traces)?;
            }
        }
        root.present().map_err(|e| e.to_string())
    };
    draw().map_err(fail(path))
}

/// Figure 4-style run figure: (a) tracking errors, (b) control signals.
pub fn run_figure(path: &Path, title: &str, samples: &[Sample]) -> Result<(), PlotError> {
    let cells = vec![
        vec![(
            "(a) tracking errors".to_string(),
            "rad".to_string(),
            error_traces(samples),
        )],
        vec![(
            "(b) control signals".to_string(),
            "N".to_string(),
            control_traces(samples),
        )],
    ];
    grid(path, title, (1200, 900), &cells, &times(samples))
}

/// Figure 5-style weights figure, one panel per axis (`axes`: the controller's weights of
/// ε, θ, ψ, [`weight_groups`]). Returns false (and writes nothing) when the controller adapts
/// no weights.
pub fn weights_figure(
    path: &Path,
    title: &str,
    samples: &[Sample],
    axes: [usize; 3],
) -> Result<bool, PlotError> {
    let groups = weight_groups(samples, axes);
    if groups.is_empty() {
        return Ok(false);
    }
    let height = 300 * groups.len() as u32 + 60;
    let cells: Vec<_> = groups
        .into_iter()
        .enumerate()
        .map(|(i, (name, traces))| {
            vec![(
                format!("({}) {name}", (b'a' + i as u8) as char),
                "N".to_string(),
                traces,
            )]
        })
        .collect();
    grid(path, title, (1200, height), &cells, &times(samples))?;
    Ok(true)
}

/// Figure 8-style comparison: one column per controller, tracking errors on top, control
/// signals below. Each panel is scaled to its own data so a chattering controller does not
/// flatten the others. The runs must share their sample times (same scenario).
pub fn comparison_figure(
    path: &Path,
    title: &str,
    runs: &[(&str, &[Sample])],
) -> Result<(), PlotError> {
    let t = runs.first().map(|(_, s)| times(s)).unwrap_or_default();
    let errors = runs
        .iter()
        .map(|(name, s)| {
            (
                format!("{name}: tracking errors"),
                "rad".to_string(),
                error_traces(s),
            )
        })
        .collect();
    let controls = runs
        .iter()
        .map(|(name, s)| {
            (
                format!("{name}: control signals"),
                "N".to_string(),
                control_traces(s),
            )
        })
        .collect();
    let width = (520 * runs.len() as u32).max(600);
    grid(path, title, (width, 820), &[errors, controls], &t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(n: usize, weights: usize) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.01;
                Sample {
                    t,
                    angles: [0.0; 3],
                    references: [0.0; 3],
                    errors: [(-t).exp() * 0.3, 0.01 * t.sin(), -(-t).exp()],
                    controls: [4.4, t.cos(), 0.1],
                    rotors: [2.2, 2.2],
                    weights: (0..weights).map(|k| k as f64 * t).collect(),
                }
            })
            .collect()
    }

    #[test]
    fn ranges_ignore_non_finite_and_survive_flat_data() {
        let tr = |values: Vec<f64>| Trace {
            label: String::new(),
            values,
            color: BLACK,
        };
        let (lo, hi) = y_range(&[tr(vec![0.0, f64::NAN, 10.0, f64::INFINITY])]);
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
        let (lo, hi) = y_range(&[tr(vec![2.0, 2.0])]);
        assert!(lo < 2.0 && hi > 2.0);
        assert_eq!(y_range(&[tr(vec![f64::NAN])]), (-1.0, 1.0));
    }

    #[test]
    fn ticks_show_enough_decimals() {
        assert_eq!(tick(0.02, 0.06), "0.020");
        assert_eq!(tick(15.0, 40.0), "15");
        assert_eq!(tick(0.5, 1.0), "0.5");
        assert_eq!(tick(-1e-17, 1.0), "0.0");
        assert_eq!(tick(2e-6, 1e-5), "2.00e-6");
    }

    #[test]
    fn weights_split_by_the_controllers_counts() {
        // it2 with the gravity weight on elevation: 26 + 25 + 25.
        let g = weight_groups(&samples(3, 76), [26, 25, 25]);
        let lens: Vec<_> = g.iter().map(|(_, t)| t.len()).collect();
        assert_eq!(lens, [26, 25, 25]);
        assert!(g[0].0.starts_with("elevation") && g[2].0.starts_with("travel"));
        // Weight k of the samples is k·t: the first pitch weight is weight 26.
        assert_eq!(g[1].1[0].values[1], 26.0 * 0.01);
        assert_eq!(g[2].1[24].values[1], 75.0 * 0.01);
        assert_eq!(weight_groups(&samples(3, 21), [7, 7, 7]).len(), 3);
        let only_e = weight_groups(&samples(3, 4), [4, 0, 0]);
        assert_eq!((only_e.len(), only_e[0].1.len()), (1, 4));
        let wrong = weight_groups(&samples(3, 76), [25, 25, 25]);
        assert_eq!(
            (wrong.len(), wrong[0].0.as_str()),
            (1, "adapted parameters")
        );
        assert!(weight_groups(&samples(3, 0), [0; 3]).is_empty());
    }

    #[test]
    fn figures_are_written_as_png() {
        let dir = std::env::temp_dir().join(format!("heli-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = samples(200, 21);
        let runs = [("it2", s.as_slice()), ("pid", s.as_slice())];
        run_figure(&dir.join("run.png"), "run", &s).unwrap();
        assert!(weights_figure(&dir.join("w.png"), "weights", &s, [7, 7, 7]).unwrap());
        assert!(!weights_figure(&dir.join("none.png"), "none", &samples(5, 0), [0; 3]).unwrap());
        comparison_figure(&dir.join("cmp.png"), "cmp", &runs).unwrap();
        for f in ["run.png", "w.png", "cmp.png"] {
            let bytes = std::fs::read(dir.join(f)).unwrap();
            assert_eq!(&bytes[1..4], b"PNG", "{f}");
        }
        assert!(!dir.join("none.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
