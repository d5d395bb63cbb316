//! The evaluation table: one row per run, like the paper's Table 3 (ζ_e, ζ_c of eq. 31) plus
//! the extra figures, with the paper's values beside ours and the ratios against `pid`
//! measured in the same matrix. Rendered as text for people or as JSON for programs.
//!
//! The paper's absolute ζ_c cannot be reproduced (shared notes, trap 6): the comparison that
//! carries over is the ratio to PID of the same run set (paper: ζ_e 0.375, ζ_c 0.95).

use super::matrix::Cell;
use crate::control::registry::ControllerKind;
use serde::Serialize;
use std::fmt::Write as _;

/// The paper's Table 3 (nominal test, idealised setting): (our controller, ζ_e, ζ_c).
pub const PAPER_TABLE_3: [(ControllerKind, f64, f64); 4] = [
    (ControllerKind::It2, 0.03, 1.10e4),
    (ControllerKind::Pid, 0.08, 1.16e4),
    (ControllerKind::Adaptive, 0.08, 1.25e4),
    (ControllerKind::Asmc, 1.34, 5.42e5),
];

/// The paper's ratios of the proposed controller to PID: ζ_e 0.03/0.08, ζ_c 1.10e4/1.16e4.
pub const PAPER_RATIOS: (f64, f64) = (0.375, 0.95);

/// The controller every ratio is taken against.
pub const RATIO_BASE: ControllerKind = ControllerKind::Pid;

/// One row of the table. Non-finite numbers serialize as JSON `null` (serde_json does so
/// for NaN and ±∞; the unit tests pin it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Scenario name.
    pub scenario: String,
    /// Profile name.
    pub profile: String,
    /// The controller (its name in JSON).
    pub controller: ControllerKind,
    /// ζ_e, rad²·s (eq. 31a); NaN when the run went non-finite.
    pub zeta_e: f64,
    /// ζ_c, N²·s (eq. 31b); NaN when the run went non-finite.
    pub zeta_c: f64,
    /// Settling time of ε and ψ into ±0.01 rad, s; `None` when never settled.
    pub settling_time: Option<f64>,
    /// Largest |e_ε| or |e_ψ|, rad.
    pub max_error: f64,
    /// Largest rotor force produced, N.
    pub peak_rotor: f64,
    /// |e| of ε, θ, ψ at the end, rad.
    pub final_error: [f64; 3],
    /// Largest |e| of ε, θ, ψ over the last second, rad.
    pub last_second_error: [f64; 3],
    /// Ticks with a controller fault.
    pub faults: u32,
    /// Whether the run stayed stable (see `eval::Metrics::stable`).
    pub stable: bool,
    /// Stable with every error of the last second inside the converged band
    /// (see `eval::Metrics::converged`).
    pub converged: bool,
    /// ζ_e / ζ_e(pid) of the same scenario and profile, when pid was flown.
    pub zeta_e_vs_pid: Option<f64>,
    /// ζ_c / ζ_c(pid) of the same scenario and profile, when pid was flown.
    pub zeta_c_vs_pid: Option<f64>,
    /// Table 3's ζ_e, on the nominal/paper rows of the four controllers it lists.
    pub paper_zeta_e: Option<f64>,
    /// Table 3's ζ_c, on the same rows.
    pub paper_zeta_c: Option<f64>,
}

/// The JSON document `evaluate --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Document<'a> {
    /// Every row, in matrix order.
    pub rows: &'a [Row],
}

/// The paper's figures for a row, if Table 3 has one (nominal scenario, paper profile).
pub fn paper_figures(
    scenario: &str,
    profile: &str,
    controller: ControllerKind,
) -> Option<(f64, f64)> {
    if scenario != "nominal" || profile != "paper" {
        return None;
    }
    PAPER_TABLE_3
        .iter()
        .find(|(c, _, _)| *c == controller)
        .map(|&(_, e, c)| (e, c))
}

/// Rows for flown cells, with the ratios against pid of the same scenario and profile.
pub fn rows(cells: &[Cell]) -> Vec<Row> {
    cells
        .iter()
        .map(|cell| {
            let m = &cell.result.metrics;
            let base = cells.iter().find(|o| {
                o.controller == RATIO_BASE
                    && o.scenario == cell.scenario
                    && o.profile == cell.profile
            });
            let ratio = |f: fn(&super::Metrics) -> f64| base.map(|b| f(m) / f(&b.result.metrics));
            let paper = paper_figures(&cell.scenario, &cell.profile, cell.controller);
            Row {
                scenario: cell.scenario.clone(),
                profile: cell.profile.clone(),
                controller: cell.controller,
                zeta_e: m.zeta_e,
                zeta_c: m.zeta_c,
                settling_time: m.settling_time,
                max_error: m.max_error,
                peak_rotor: m.peak_rotor,
                final_error: m.final_error,
                last_second_error: m.last_second_error,
                faults: m.faults,
                stable: m.stable,
                converged: m.converged,
                zeta_e_vs_pid: ratio(|m| m.zeta_e),
                zeta_c_vs_pid: ratio(|m| m.zeta_c),
                paper_zeta_e: paper.map(|p| p.0),
                paper_zeta_c: paper.map(|p| p.1),
            }
        })
        .collect()
}

/// The rows as one JSON object `{"rows": [...]}` on one line.
pub fn to_json(rows: &[Row]) -> serde_json::Result<String> {
    serde_json::to_string(&Document { rows })
}

/// A number in at most 4 significant digits, switching to exponent form outside
/// [1e-3, 1e5); `-` for non-finite values.
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return "-".to_string();
    }
    let a = v.abs();
    if a == 0.0 {
        return "0".to_string();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// `converged`, `bounded` (stable, an offset left) or `UNSTABLE`.
fn outcome(r: &Row) -> &'static str {
    match (r.stable, r.converged) {
        (true, true) => "converged",
        (true, false) => "bounded",
        _ => "UNSTABLE",
    }
}

/// An error in rad as mrad with two decimals (whole mrad from 1000 on).
fn mrad(e: f64) -> String {
    let m = e * 1e3;
    match m.abs() {
        a if !a.is_finite() => "-".to_string(),
        a if a >= 1000.0 => format!("{m:.0}"),
        _ => format!("{m:.2}"),
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), num)
}

/// The table as text: one block per scenario × profile, one line per controller, then a
/// note on what the paper's figures mean.
pub fn render(rows: &[Row]) -> String {
    let mut out = String::new();
    let mut block: Option<(&str, &str)> = None;
    for r in rows {
        if block != Some((&r.scenario, &r.profile)) {
            if block.is_some() {
                out.push('\n');
            }
            block = Some((&r.scenario, &r.profile));
            let _ = writeln!(out, "{} · {}", r.scenario, r.profile);
            let _ = writeln!(
                out,
                "  {:<10} {:>9} {:>7} {:>9} {:>8} {:>7} {:>7} {:>8} {:>8} {:>7} {:>20} {:>9}",
                "controller",
                "ζ_e",
                "paper",
                "ζ_c",
                "paper",
                "ζe/pid",
                "ζc/pid",
                "settle s",
                "max |e|",
                "peak F",
                "end |e| ε/θ/ψ mrad",
                "outcome"
            );
        }
        let fe = r.final_error.map(mrad);
        let _ = writeln!(
            out,
            "  {:<10} {:>9} {:>7} {:>9} {:>8} {:>7} {:>7} {:>8} {:>8} {:>7} {:>20} {:>9}",
            r.controller,
            num(r.zeta_e),
            opt(r.paper_zeta_e),
            num(r.zeta_c),
            opt(r.paper_zeta_c),
            opt(r.zeta_e_vs_pid),
            opt(r.zeta_c_vs_pid),
            opt(r.settling_time),
            num(r.max_error),
            num(r.peak_rotor),
            format!("{}/{}/{}", fe[0], fe[1], fe[2]),
            outcome(r)
        );
    }
    let _ = writeln!(
        out,
        "\nζ_e rad²·s, ζ_c N²·s (eq. 31); errors rad; forces N. `paper` = Table 3 (nominal, paper setting).\n\
         Paper's ratios to PID: ζ_e {} and ζ_c {}. Its absolute ζ_c is not reproducible (hover alone\n\
         costs ≈ 4.4² N²·s per second): compare the ratio columns, measured in this run.",
        PAPER_RATIOS.0, PAPER_RATIOS.1
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::{Metrics, RunResult};

    fn cell(scenario: &str, profile: &str, controller: &str, zeta_e: f64, zeta_c: f64) -> Cell {
        Cell {
            scenario: scenario.into(),
            profile: profile.into(),
            controller: controller.parse().unwrap(),
            result: RunResult {
                metrics: Metrics {
                    zeta_e,
                    zeta_c,
                    settling_time: Some(1.5),
                    max_error: 0.3,
                    peak_rotor: 4.0,
                    final_error: [1e-4, 2e-4, 3e-4],
                    last_second_error: [1e-3; 3],
                    faults: 0,
                    stable: zeta_e.is_finite(),
                    converged: zeta_e.is_finite(),
                    pitch_exceeded: false,
                    bounded_end: zeta_e.is_finite(),
                },
                samples: Vec::new(),
                weight_axes: [0; 3],
            },
        }
    }

    #[test]
    fn ratios_against_pid_of_the_same_cell_and_paper_figures_on_nominal_paper_only() {
        let cells = [
            cell("nominal", "paper", "it2", 0.03, 110.0),
            cell("nominal", "paper", "pid", 0.08, 116.0),
            cell("nominal", "rig", "it2", 0.5, 10.0),
            cell("nominal", "rig", "pid", 0.25, 20.0),
            cell("mass-half", "paper", "it2", 0.1, 1.0),
        ];
        let r = rows(&cells);
        assert!((r[0].zeta_e_vs_pid.unwrap() - 0.375).abs() < 1e-12);
        assert!((r[0].zeta_c_vs_pid.unwrap() - 110.0 / 116.0).abs() < 1e-12);
        assert_eq!(r[0].paper_zeta_e, Some(0.03));
        assert_eq!(r[1].paper_zeta_c, Some(1.16e4));
        assert_eq!(r[1].zeta_e_vs_pid, Some(1.0));
        assert_eq!(r[2].zeta_e_vs_pid, Some(2.0));
        assert_eq!(r[2].paper_zeta_e, None);
        assert_eq!(r[4].zeta_e_vs_pid, None, "no pid flown in that cell");
    }

    #[test]
    fn json_is_one_object_and_nan_becomes_null() {
        let cells = [
            cell("nominal", "paper", "it2", f64::NAN, f64::INFINITY),
            cell("nominal", "paper", "pid", 0.08, 116.0),
        ];
        let text = to_json(&rows(&cells)).unwrap();
        assert!(!text.contains('\n'));
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let obj = v.as_object().unwrap();
        assert_eq!(obj.len(), 1);
        let row = &obj["rows"][0];
        assert!(row["zeta_e"].is_null());
        assert!(row["zeta_c"].is_null());
        assert!(row["zeta_e_vs_pid"].is_null());
        assert_eq!(row["stable"], false);
        for key in [
            "scenario",
            "profile",
            "controller",
            "settling_time",
            "final_error",
            "peak_rotor",
        ] {
            assert!(row.get(key).is_some(), "missing {key}");
        }
        assert_eq!(obj["rows"][1]["zeta_e"], 0.08);
    }

    #[test]
    fn numbers_render_compactly() {
        assert_eq!(num(0.03), "0.03000");
        assert_eq!(num(1234.5678), "1235");
        assert_eq!(num(12.346), "12.35");
        assert_eq!(num(1.1e4), "11000");
        assert_eq!(num(5.42e5), "5.42e5");
        assert_eq!(num(1.2e-5), "1.20e-5");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(f64::NAN), "-");
    }

    #[test]
    fn text_table_has_blocks_and_marks_unstable_runs() {
        let cells = [
            cell("nominal", "paper", "it2", 0.03, 110.0),
            cell("nominal", "paper", "pid", f64::NAN, f64::NAN),
            cell("nominal", "rig", "it2", 0.5, 10.0),
        ];
        let text = render(&rows(&cells));
        assert!(text.contains("nominal · paper") && text.contains("nominal · rig"));
        assert!(
            text.lines()
                .any(|l| l.trim_start().starts_with("pid") && l.ends_with("UNSTABLE"))
        );
        assert!(text.contains("0.375"));
    }
}
