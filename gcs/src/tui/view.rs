//! Drawing: `draw(frame, app, gcs, now)` renders the whole screen from the app's state and
//! the core's, and changes neither. Tests render it into ratatui's `TestBackend`.

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Axis, Block, Cell, Chart, Clear, Dataset, GraphType, Paragraph, Row, Table, Wrap,
};

use super::app::{App, KEYS, Overlay, Tone};
use super::param_browser::ParamBrowser;
use crate::model::history::History;
use crate::model::telemetry::Telemetry;
use crate::model::{Connection, Gcs, Vehicle};
use heli_protocol::dialect::MavSeverity;
use heli_protocol::telemetry::NamedValue;
use heli_protocol::telemetry::weights::Axis as WeightAxis;

fn fmt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "—".into(), |x| format!("{x:.decimals$}"))
}

fn conn_span(v: &Vehicle, now: f64, lost_after: f64) -> Span<'static> {
    match v.connection(now, lost_after) {
        Connection::Connected => Span::styled("ok", Style::new().fg(Color::Green)),
        Connection::Lost(a) => Span::styled(
            format!("LOST {a:.0}s"),
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        ),
    }
}

/// "refused N" in red when signing refused frames claiming this vehicle (a wrong key on one
/// side, or someone else talking as the vehicle).
fn refused_span(v: &Vehicle) -> Span<'static> {
    match v.link.refused() {
        0 => Span::raw(""),
        n => Span::styled(
            format!("  refused {n}"),
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        ),
    }
}

fn header(f: &mut Frame, area: Rect, app: &App, gcs: &Gcs, now: f64) {
    let cfg = gcs.config();
    let mut spans = vec![
        Span::styled(" heli-gcs ", Style::new().bold().reversed()),
        Span::raw(format!(
            " us {}/{} │ vehicles: ",
            cfg.system_id, cfg.component_id
        )),
    ];
    if gcs.vehicles().is_empty() {
        spans.push(Span::styled(
            "none heard yet",
            Style::new().fg(Color::Yellow),
        ));
    }
    for v in gcs.vehicles().values() {
        let sel = app.selected == Some(v.system_id);
        let style = if sel {
            Style::new().bold().fg(Color::Cyan)
        } else {
            Style::new()
        };
        spans.push(Span::styled(
            format!(
                "{}{} {} ",
                if sel { "▶" } else { " " },
                v.system_id,
                v.mode_name()
            ),
            style,
        ));
        spans.push(conn_span(v, now, cfg.lost_after));
        spans.push(Span::raw(" │"));
    }
    f.render_widget(Paragraph::new(Line::from(spans)), area);
}

fn state_panel(f: &mut Frame, area: Rect, v: &Vehicle, gcs: &Gcs, now: f64) {
    let t = &v.telemetry;
    let deg = |a: Option<[f64; 3]>, k: usize| a.map(|a| a[k].to_degrees());
    let armed = if t.armed {
        Span::styled("ARMED", Style::new().fg(Color::Red).bold())
    } else {
        Span::styled("disarmed", Style::new().fg(Color::Green))
    };
    let mut lines = vec![
        Line::from(vec![
            Span::styled(v.mode_name(), Style::new().bold().fg(Color::Cyan)),
            Span::raw("  "),
            armed,
            Span::raw(format!("  {}", t.system_status)),
        ]),
        Line::from(vec![
            Span::raw("link "),
            conn_span(v, now, gcs.config().lost_after),
            Span::raw(format!(
                "  hb {} s  loss {:.1}%  {:.0} msg/s",
                fmt(v.link.heartbeat_age(now), 1),
                100.0 * v.link.loss(),
                v.link.total_rate(now)
            )),
            refused_span(v),
        ]),
        Line::from(format!(
            "ATTITUDE {:.0} Hz  vehicle t {} s",
            v.link.rate(30, now),
            fmt(t.time_boot, 1)
        )),
        Line::from(""),
        Line::from("            meas      ref      err").bold(),
    ];
    let e = t.errors();
    for (k, name) in [(0, "ε elev "), (1, "θ pitch"), (2, "ψ trav ")] {
        lines.push(Line::from(format!(
            "{name} {:>8} {:>8} {:>8}",
            fmt(deg(t.angles, k), 2),
            fmt(deg(t.references, k), 2),
            fmt(deg(e, k), 2)
        )));
    }
    lines.push(Line::from(""));
    lines.push(Line::from(format!(
        "rotors  F_f {} N  F_b {} N",
        fmt(t.rotors.map(|r| r[0]), 3),
        fmt(t.rotors.map(|r| r[1]), 3)
    )));
    let i = t.inputs();
    lines.push(Line::from(format!(
        "inputs  v1 {}  v2 {}  u2 {}",
        fmt(i.map(|x| x[0]), 2),
        fmt(i.map(|x| x[1]), 2),
        fmt(i.map(|x| x[2]), 2)
    )));
    lines.push(Line::from(format!(
        "ζ_e {}  ζ_c {}",
        fmt(t.value(NamedValue::ZetaE), 4),
        fmt(t.value(NamedValue::ZetaC), 1)
    )));
    let w = t.weights_trimmed();
    if w.is_empty() {
        lines.push(Line::from("weights —"));
    } else {
        let max = w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let rms = (w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64).sqrt();
        lines.push(Line::from(format!(
            "weights {}  |w|max {max:.3}  rms {rms:.3}",
            w.len()
        )));
        for (name, group) in weight_groups(t) {
            lines.push(Line::from(format!("  {name} {}", bars(group, max, 34))));
        }
    }
    if let Some((seq, total, state)) = &t.mission {
        if *total == u16::MAX || *total == 0 {
            lines.push(Line::from("mission: none uploaded"));
        } else {
            lines.push(Line::from(format!(
                "mission item {seq} of {total}  {state}"
            )));
        }
    }

    let block = Block::bordered().title(format!(" Vehicle {} ", v.system_id));
    f.render_widget(Paragraph::new(lines).block(block), area);
}

/// The weights split per axis by the layout the vehicle sends with them (ε, θ, ψ, the
/// protocol's `WEIGHT_AXES`; an axis without weights is left out), else one group.
fn weight_groups(t: &Telemetry) -> Vec<(&'static str, &[f64])> {
    match t.weight_split() {
        Some(split) => split
            .into_iter()
            .filter(|(_, w)| !w.is_empty())
            .map(|(axis, w)| (axis_symbol(axis), w))
            .collect(),
        None => vec![("w", t.weights_trimmed())],
    }
}

fn axis_symbol(axis: WeightAxis) -> &'static str {
    match axis {
        WeightAxis::Elevation => "ε",
        WeightAxis::Pitch => "θ",
        WeightAxis::Travel => "ψ",
    }
}

/// |w| of each weight as a bar glyph scaled to `max`, at most `width` of them.
fn bars(w: &[f64], max: f64, width: usize) -> String {
    const GLYPHS: [char; 8] = ['▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    let mut s: String = w
        .iter()
        .take(width)
        .map(|x| {
            let level = if max > 0.0 { x.abs() / max } else { 0.0 };
            GLYPHS[((level * 7.0).round() as usize).min(7)]
        })
        .collect();
    if w.len() > width {
        s.push('…');
    }
    s
}

/// Data bounds of some series with a margin; a flat or empty set gets a unit span.
fn y_bounds(series: &[&[(f64, f64)]]) -> [f64; 2] {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter().map(|p| p.1))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return [-1.0, 1.0];
    }
    let pad = ((hi - lo) * 0.1).max(0.5);
    [lo - pad, hi + pad]
}

/// A scrolling chart of the last `window` seconds; later series draw over earlier ones, so
/// references go first and the measured value stays visible on top.
fn chart(
    f: &mut Frame,
    area: Rect,
    title: &str,
    series: &[(&str, Color, &History)],
    now: f64,
    window: f64,
) {
    let since = now - window;
    let data: Vec<Vec<(f64, f64)>> = series.iter().map(|s| s.2.since(since)).collect();
    let refs: Vec<&[(f64, f64)]> = data.iter().map(Vec::as_slice).collect();
    let y = y_bounds(&refs);
    let datasets: Vec<Dataset> = series
        .iter()
        .zip(&data)
        .map(|((name, color, _), d)| {
            Dataset::default()
                .name(name.to_string())
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(*color))
                .data(d)
        })
        .collect();
    let c = Chart::new(datasets)
        .block(Block::bordered().title(format!(" {title} ")))
        .hidden_legend_constraints((Constraint::Ratio(1, 3), Constraint::Ratio(1, 1)))
        .x_axis(
            Axis::default()
                .bounds([since, now])
                .labels([format!("-{window:.0}s"), "now".to_string()]),
        )
        .y_axis(
            Axis::default()
                .bounds(y)
                .labels([format!("{:.1}", y[0]), format!("{:.1}", y[1])]),
        );
    f.render_widget(c, area);
}

fn severity_style(s: MavSeverity) -> Style {
    match s as u32 {
        0..=3 => Style::new().fg(Color::Red).bold(),
        4 => Style::new().fg(Color::Yellow),
        5 => Style::new().fg(Color::Cyan),
        _ => Style::new(),
    }
}

fn log_pane(f: &mut Frame, area: Rect, gcs: &Gcs) {
    let rows = usize::from(area.height.saturating_sub(2));
    let log = gcs.log();
    let lines: Vec<Line> = log
        .iter()
        .skip(log.len().saturating_sub(rows))
        .map(|l| {
            let sev = format!("{:?}", l.severity);
            let sev = sev.trim_start_matches("MAV_SEVERITY_").to_string();
            Line::from(vec![
                Span::raw(format!("{:7.1}s sys {:<3} ", l.t, l.sysid)),
                Span::styled(format!("{sev:<8} "), severity_style(l.severity)),
                Span::raw(l.text.clone()),
            ])
        })
        .collect();
    f.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" Messages (STATUSTEXT) ")),
        area,
    );
}

fn footer(f: &mut Frame, area: Rect, app: &App) {
    let (tone, text) = &app.status;
    let style = match tone {
        Tone::Info => Style::new(),
        Tone::Good => Style::new().fg(Color::Green),
        Tone::Bad => Style::new().fg(Color::Red).bold(),
    };
    let line = Line::from(vec![
        Span::styled(format!(" {text}"), style),
        Span::raw("   "),
        Span::styled(
            "? help  a arm  d disarm  m mode  ↑↓←→ nudge  s setpoint  g/x mission  p params  q quit",
            Style::new().dim(),
        ),
    ]);
    f.render_widget(Paragraph::new(line), area);
}

/// A centred rectangle `w`×`h` (clipped to `area`).
fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    )
}

fn popup(f: &mut Frame, area: Rect, title: &str, lines: Vec<Line>) {
    f.render_widget(Clear, area);
    f.render_widget(
        Paragraph::new(lines).wrap(Wrap { trim: false }).block(
            Block::bordered()
                .title(format!(" {title} "))
                .style(Style::new().bold()),
        ),
        area,
    );
}

fn param_overlay(f: &mut Frame, area: Rect, b: &ParamBrowser, gcs: &Gcs, sysid: u8) {
    let area = centered(
        area,
        area.width.saturating_sub(8),
        area.height.saturating_sub(4),
    );
    f.render_widget(Clear, area);
    let v = gcs.vehicle(sysid);
    let names = b.names(gcs, sysid);
    let count = v.and_then(|v| v.params.count).unwrap_or(0);
    let title = format!(
        " Parameters of vehicle {sysid}: {} of {count} received{} ",
        v.map_or(0, |v| v.params.values.len()),
        if b.filter.is_empty() {
            String::new()
        } else {
            format!(", filter {:?}", b.filter)
        }
    );
    let block = Block::bordered().title(title);
    let inner = block.inner(area);
    f.render_widget(block, area);
    let [list, detail] = Layout::vertical([Constraint::Min(3), Constraint::Length(6)]).areas(inner);
    let visible = usize::from(list.height.saturating_sub(1)).max(1);
    let sel = b.selected.min(names.len().saturating_sub(1));
    let first = sel.saturating_sub(visible - 1);
    let meta = v.map(|v| &v.metadata);
    let rows: Vec<Row> = names
        .iter()
        .enumerate()
        .skip(first)
        .take(visible)
        .map(|(i, n)| {
            let value = v
                .and_then(|v| v.params.values.get(n))
                .map_or_else(String::new, |p| p.value.to_string());
            let (unit, range) = meta.map_or((String::new(), String::new()), |m| m.columns(n));
            let row = Row::new([
                Cell::from(n.clone()),
                Cell::from(value),
                Cell::from(unit),
                Cell::from(range),
            ]);
            if i == sel { row.reversed() } else { row }
        })
        .collect();
    let table = Table::new(
        rows,
        [
            Constraint::Length(17),
            Constraint::Length(14),
            Constraint::Length(9),
            Constraint::Min(10),
        ],
    )
    .header(Row::new(["name", "value", "unit", "accepted"]).bold());
    f.render_widget(table, list);
    let mut lines = Vec::new();
    if let Some(n) = names.get(sel) {
        match meta.and_then(|m| m.get(n)) {
            Some(m) => {
                lines.push(Line::from(format!("{n}: {}", m.short_desc)));
                lines.push(Line::from(format!(
                    "range {}  default {}",
                    m.range_text(),
                    fmt(m.default, 4)
                )));
            }
            None => {
                let why = meta.and_then(|m| m.note()).unwrap_or_default();
                lines.push(Line::from(format!("{n}: no description known ({why})")));
            }
        }
    } else if count == 0 {
        lines.push(Line::from("waiting for the parameter list… (r asks again)"));
    }
    if let Some(text) = &b.editing {
        lines.push(Line::from(format!("new value: {text}█   (Enter send, Esc cancel)")).bold());
    } else if b.searching {
        lines.push(Line::from(format!("search: {}█   (Enter done)", b.filter)).bold());
    }
    match &b.last {
        Some(Ok(t)) => lines.push(Line::styled(t.clone(), Style::new().fg(Color::Green))),
        Some(Err(t)) => lines.push(Line::styled(t.clone(), Style::new().fg(Color::Red).bold())),
        None => {
            lines.push(Line::from("↑↓ select  / search  Enter edit  r reload  Esc close").dim())
        }
    }
    f.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }), detail);
}

/// Draw the whole screen.
pub fn draw(f: &mut Frame, app: &App, gcs: &Gcs, now: f64) {
    let area = f.area();
    let [top, body, messages, bottom] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(10),
        Constraint::Length(7),
        Constraint::Length(1),
    ])
    .areas(area);
    header(f, top, app, gcs, now);
    let [left, right] =
        Layout::horizontal([Constraint::Length(42), Constraint::Min(20)]).areas(body);
    match app.selected.and_then(|s| gcs.vehicle(s)) {
        Some(v) => {
            state_panel(f, left, v, gcs, now);
            let [a, b, c, d] = Layout::vertical([Constraint::Ratio(1, 4); 4]).areas(right);
            let h = &v.telemetry.history;
            let w = app.plot_window;
            chart(
                f,
                a,
                "Elevation ε vs reference (deg)",
                &[
                    ("ε*", Color::Red, &h.elevation_ref),
                    ("ε", Color::Cyan, &h.elevation),
                ],
                now,
                w,
            );
            chart(
                f,
                b,
                "Travel ψ vs reference (deg)",
                &[
                    ("ψ*", Color::Red, &h.travel_ref),
                    ("ψ", Color::Cyan, &h.travel),
                ],
                now,
                w,
            );
            chart(
                f,
                c,
                "Pitch θ vs command (deg)",
                &[
                    ("θ*", Color::Yellow, &h.pitch_ref),
                    ("θ", Color::Green, &h.pitch),
                ],
                now,
                w,
            );
            chart(
                f,
                d,
                "Control: rotor forces, v1 v2 u2 (N)",
                &[
                    ("F_f", Color::Red, &h.front),
                    ("F_b", Color::Blue, &h.back),
                    ("v1", Color::Green, &h.v1),
                    ("v2", Color::Magenta, &h.v2),
                    ("u2", Color::Yellow, &h.u2),
                ],
                now,
                w,
            );
        }
        None => {
            let text = vec![
                Line::from("No vehicle heard yet."),
                Line::from(""),
                Line::from(
                    "Start one with `heli-vehicle run` (it pushes to udpout:127.0.0.1:14550),",
                ),
                Line::from("or run `heli-gcs demo`."),
            ];
            f.render_widget(
                Paragraph::new(text).block(Block::bordered().title(" Waiting ")),
                body,
            );
        }
    }
    log_pane(f, messages, gcs);
    footer(f, bottom, app);
    match &app.overlay {
        Overlay::None => {}
        Overlay::Help => {
            let lines: Vec<Line> = KEYS
                .iter()
                .map(|(k, what)| {
                    Line::from(vec![
                        Span::styled(format!("{k:<16}"), Style::new().fg(Color::Cyan)),
                        Span::raw(*what),
                    ])
                })
                .collect();
            let h = KEYS.len() as u16 + 2;
            popup(f, centered(area, 84, h), "Keys", lines);
        }
        Overlay::Confirm(_) => {
            let q = app.question().unwrap_or_default();
            popup(f, centered(area, 64, 3), "Confirm", vec![Line::from(q)]);
        }
        Overlay::ModeMenu => {
            let lines = vec![
                Line::from("h  HOLD     hold the present attitude"),
                Line::from("t  TRACK    follow setpoints"),
                Line::from("m  MISSION  fly the uploaded mission"),
                Line::from("l  LAND     descend to rest, then disarm"),
                Line::from("any other key cancels").dim(),
            ];
            popup(f, centered(area, 50, 7), "Mode", lines);
        }
        Overlay::Setpoint(text) => {
            let lines = vec![
                Line::from("elevation travel, degrees (e.g. 10 90), Enter sends"),
                Line::from(format!("> {text}█")),
            ];
            popup(f, centered(area, 60, 4), "Setpoint", lines);
        }
        Overlay::Params(b) => {
            if let Some(s) = app.selected {
                param_overlay(f, body, b, gcs, s);
            }
        }
    }
}
