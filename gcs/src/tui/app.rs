//! The interactive view's own state and its reaction to keys: which vehicle is selected,
//! which overlay is open, what the last request answered. Pure: keys and the core in, the
//! core's transactions started and the state changed; no terminal, no clock reads.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use heli_protocol::FlightMode;

use super::param_browser::ParamBrowser;
use crate::model::tx::Success;
use crate::model::{Event, Gcs};

/// Elevation nudge per arrow key, deg.
pub const NUDGE_ELEVATION: f64 = 1.0;
/// Travel nudge per arrow key, deg.
pub const NUDGE_TRAVEL: f64 = 5.0;

/// A request that needs a yes before it is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Confirm {
    /// Arm.
    Arm,
    /// Disarm (LAND or STANDBY only).
    Disarm,
    /// Disarm in any mode.
    ForceDisarm,
    /// Start the mission.
    StartMission,
}

impl Confirm {
    fn question(self, sysid: u8) -> String {
        match self {
            Confirm::Arm => format!("Arm vehicle {sysid}? Rotors start. (y/n)"),
            Confirm::Disarm => format!("Disarm vehicle {sysid}? (y/n)"),
            Confirm::ForceDisarm => {
                format!("FORCE disarm vehicle {sysid}? Rotors stop at once, it falls. (y/n)")
            }
            Confirm::StartMission => format!("Start the mission on vehicle {sysid}? (y/n)"),
        }
    }
}

/// What covers the main view.
#[derive(Debug, Clone, PartialEq)]
pub enum Overlay {
    /// Nothing.
    None,
    /// The key list.
    Help,
    /// A yes/no question.
    Confirm(Confirm),
    /// Pick a mode.
    ModeMenu,
    /// Typing "ELEVATION TRAVEL" in degrees.
    Setpoint(String),
    /// The parameter browser/editor.
    Params(ParamBrowser),
}

/// How a status line message looks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tone {
    /// Neutral.
    Info,
    /// Success.
    Good,
    /// Refusal or failure.
    Bad,
}

/// Whether the loop goes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Keep running.
    Continue,
    /// Leave.
    Quit,
}

/// The view's state.
#[derive(Debug, Clone, PartialEq)]
pub struct App {
    /// The selected vehicle's system id.
    pub selected: Option<u8>,
    /// What covers the view.
    pub overlay: Overlay,
    /// The last message for the status line.
    pub status: (Tone, String),
    /// Setpoint being nudged (ε*, ψ* deg), set from the vehicle's references on first use.
    pub setpoint: Option<(f64, f64)>,
    /// Seconds of history the plots show.
    pub plot_window: f64,
}

impl Default for App {
    fn default() -> Self {
        App {
            selected: None,
            overlay: Overlay::None,
            status: (
                Tone::Info,
                "waiting for a vehicle… (? for help, q to quit)".into(),
            ),
            setpoint: None,
            plot_window: 30.0,
        }
    }
}

fn mode_key(c: char) -> Option<FlightMode> {
    match c.to_ascii_lowercase() {
        '1' | 'h' => Some(FlightMode::Hold),
        '2' | 't' => Some(FlightMode::Track),
        '3' | 'm' => Some(FlightMode::Mission),
        '4' | 'l' => Some(FlightMode::Land),
        _ => None,
    }
}

impl App {
    fn say(&mut self, tone: Tone, text: impl Into<String>) {
        self.status = (tone, text.into());
    }

    /// Follow the core's events: select the first vehicle, report finished requests.
    pub fn on_events(&mut self, events: &[Event], gcs: &Gcs) {
        for e in events {
            match e {
                Event::NewVehicle(s) => {
                    if self.selected.is_none() {
                        self.selected = Some(*s);
                        self.say(Tone::Info, format!("vehicle {s} connected"));
                    }
                }
                Event::Finished { what, outcome, .. } => match outcome {
                    Ok(Success::Params(p)) => {
                        self.say(Tone::Good, format!("{} parameters received", p.len()))
                    }
                    Ok(Success::Param { name, value }) => {
                        self.say(Tone::Good, format!("{name} = {value}"));
                        if let Overlay::Params(b) = &mut self.overlay {
                            b.result(Ok(format!("{name} = {value}")));
                        }
                    }
                    Ok(_) => self.say(Tone::Good, format!("{what}: accepted")),
                    Err(err) => {
                        if let Overlay::Params(b) = &mut self.overlay
                            && what.starts_with("PARAM_SET")
                        {
                            b.result(Err(err.to_string()));
                        }
                        self.say(Tone::Bad, err.to_string());
                    }
                },
                Event::Text(_) => {}
            }
        }
        if self.selected.is_none() {
            self.selected = gcs.vehicles().keys().next().copied();
        }
    }

    fn cycle_vehicle(&mut self, gcs: &Gcs, forward: bool) {
        let ids: Vec<u8> = gcs.vehicles().keys().copied().collect();
        if ids.is_empty() {
            return;
        }
        let pos = self
            .selected
            .and_then(|s| ids.iter().position(|&i| i == s))
            .unwrap_or(0);
        let next = if forward {
            (pos + 1) % ids.len()
        } else {
            (pos + ids.len() - 1) % ids.len()
        };
        self.selected = Some(ids[next]);
        self.setpoint = None;
        if let Overlay::Params(_) = self.overlay {
            self.overlay = Overlay::Params(ParamBrowser::default());
        }
        self.say(Tone::Info, format!("vehicle {} selected", ids[next]));
    }

    fn send_setpoint(&mut self, gcs: &mut Gcs, elevation: f64, travel: f64) {
        let Some(s) = self.selected else { return };
        let Some(v) = gcs.vehicle(s) else { return };
        if v.mode() != Some(FlightMode::Track) {
            self.say(
                Tone::Bad,
                format!(
                    "vehicle {s} is in {}: setpoints need TRACK (m, then t)",
                    v.mode_name()
                ),
            );
            return;
        }
        let boot = v.telemetry.time_boot.map_or(0, |t| (t * 1000.0) as u32);
        gcs.setpoint(s, elevation.to_radians(), travel.to_radians(), boot);
        self.setpoint = Some((elevation, travel));
        self.say(
            Tone::Info,
            format!("setpoint ε* {elevation:.1}°, ψ* {travel:.1}° sent to vehicle {s}"),
        );
    }

    fn nudge(&mut self, gcs: &mut Gcs, de: f64, dt: f64) {
        let Some(s) = self.selected else { return };
        let base = self.setpoint.or_else(|| {
            let t = &gcs.vehicle(s)?.telemetry;
            let r = t.references.or(t.angles)?;
            Some((r[0].to_degrees(), r[2].to_degrees()))
        });
        if let Some((e, t)) = base {
            self.send_setpoint(gcs, e + de, t + dt);
        }
    }

    fn confirmed(&mut self, c: Confirm, gcs: &mut Gcs, now: f64) {
        let Some(s) = self.selected else { return };
        match c {
            Confirm::Arm => gcs.arm(s, true, false, now),
            Confirm::Disarm => gcs.arm(s, false, false, now),
            Confirm::ForceDisarm => gcs.arm(s, false, true, now),
            Confirm::StartMission => gcs.mission_start(s, now),
        };
        self.say(Tone::Info, "sent; waiting for the vehicle's answer…");
    }

    /// React to one key at `now`.
    pub fn on_key(&mut self, key: KeyEvent, gcs: &mut Gcs, now: f64) -> Control {
        if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
            return Control::Quit;
        }
        let overlay = std::mem::replace(&mut self.overlay, Overlay::None);
        match overlay {
            Overlay::None => return self.main_key(key, gcs, now),
            Overlay::Help => {} // any key closes it
            Overlay::Confirm(c) => match key.code {
                KeyCode::Char('y' | 'Y') => self.confirmed(c, gcs, now),
                _ => self.say(Tone::Info, "cancelled"),
            },
            Overlay::ModeMenu => match key.code {
                KeyCode::Char(c) if mode_key(c).is_some() => {
                    if let (Some(m), Some(s)) = (mode_key(c), self.selected) {
                        gcs.set_mode(s, m, now);
                        self.say(Tone::Info, format!("mode {m} requested…"));
                    }
                }
                _ => self.say(Tone::Info, "cancelled"),
            },
            Overlay::Setpoint(mut text) => match key.code {
                KeyCode::Enter => self.typed_setpoint(&text, gcs),
                KeyCode::Esc => self.say(Tone::Info, "cancelled"),
                KeyCode::Backspace => {
                    text.pop();
                    self.overlay = Overlay::Setpoint(text);
                }
                KeyCode::Char(c) if c.is_ascii_digit() || " .-+,".contains(c) => {
                    if text.len() < 32 {
                        text.push(c);
                    }
                    self.overlay = Overlay::Setpoint(text);
                }
                _ => self.overlay = Overlay::Setpoint(text),
            },
            Overlay::Params(mut b) => {
                if let Some(s) = self.selected {
                    if b.on_key(key, gcs, s, now) {
                        self.overlay = Overlay::Params(b);
                    }
                } else {
                    self.say(Tone::Bad, "no vehicle selected");
                }
            }
        }
        Control::Continue
    }

    fn typed_setpoint(&mut self, text: &str, gcs: &mut Gcs) {
        let nums: Vec<Result<f64, _>> = text
            .split([' ', ','])
            .filter(|p| !p.is_empty())
            .map(str::parse::<f64>)
            .collect();
        match nums.as_slice() {
            [Ok(e), Ok(t)] if e.is_finite() && t.is_finite() => self.send_setpoint(gcs, *e, *t),
            _ => self.say(
                Tone::Bad,
                format!(
                    "{text:?}: type two numbers in degrees, elevation then travel (e.g. 10 90)"
                ),
            ),
        }
    }

    fn main_key(&mut self, key: KeyEvent, gcs: &mut Gcs, now: f64) -> Control {
        let have = self.selected.is_some_and(|s| gcs.vehicle(s).is_some());
        match key.code {
            KeyCode::Char('q') => return Control::Quit,
            KeyCode::Char('?') | KeyCode::F(1) => self.overlay = Overlay::Help,
            KeyCode::Tab => self.cycle_vehicle(gcs, true),
            KeyCode::BackTab => self.cycle_vehicle(gcs, false),
            _ if !have => self.say(Tone::Bad, "no vehicle yet: waiting for a heartbeat"),
            KeyCode::Char('a') => self.overlay = Overlay::Confirm(Confirm::Arm),
            KeyCode::Char('d') => self.overlay = Overlay::Confirm(Confirm::Disarm),
            KeyCode::Char('D') => self.overlay = Overlay::Confirm(Confirm::ForceDisarm),
            KeyCode::Char('g') => self.overlay = Overlay::Confirm(Confirm::StartMission),
            KeyCode::Char('x') => {
                if let Some(s) = self.selected {
                    gcs.set_mode(s, FlightMode::Hold, now);
                    self.say(Tone::Info, "mission stop: HOLD requested…");
                }
            }
            KeyCode::Char('m') => self.overlay = Overlay::ModeMenu,
            KeyCode::Char('s') => self.overlay = Overlay::Setpoint(String::new()),
            KeyCode::Char('p') => {
                if let Some(s) = self.selected
                    && !gcs.vehicle(s).is_some_and(|v| v.params.complete())
                {
                    gcs.param_list(s, now);
                }
                if let Some(s) = self.selected
                    && gcs.vehicle(s).is_some_and(|v| {
                        matches!(v.metadata, crate::model::param_meta::MetaState::NotAsked)
                    })
                {
                    gcs.param_metadata(s, now);
                }
                self.overlay = Overlay::Params(ParamBrowser::default());
            }
            KeyCode::Up => self.nudge(gcs, NUDGE_ELEVATION, 0.0),
            KeyCode::Down => self.nudge(gcs, -NUDGE_ELEVATION, 0.0),
            KeyCode::Right => self.nudge(gcs, 0.0, NUDGE_TRAVEL),
            KeyCode::Left => self.nudge(gcs, 0.0, -NUDGE_TRAVEL),
            _ => {}
        }
        Control::Continue
    }

    /// The overlay's question, for the view.
    pub fn question(&self) -> Option<String> {
        match (&self.overlay, self.selected) {
            (Overlay::Confirm(c), Some(s)) => Some(c.question(s)),
            _ => None,
        }
    }
}

/// The help overlay's lines: (keys, what they do).
pub const KEYS: &[(&str, &str)] = &[
    ("?  F1", "this help (any key closes it)"),
    ("q  Ctrl-C", "quit (the terminal is restored)"),
    ("Tab  Shift-Tab", "next / previous vehicle"),
    ("a", "arm (asks first)"),
    (
        "d  /  D",
        "disarm in LAND/STANDBY  /  force disarm in any mode (asks first)",
    ),
    (
        "m",
        "change mode: h HOLD, t TRACK, m MISSION, l LAND (or 1-4)",
    ),
    ("↑ ↓", "nudge the elevation setpoint ±1° (TRACK)"),
    ("← →", "nudge the travel setpoint ∓5° (TRACK)"),
    ("s", "type a setpoint: ELEVATION TRAVEL in degrees, Enter"),
    (
        "g  /  x",
        "start the mission (asks first)  /  stop it (HOLD)",
    ),
    (
        "p",
        "parameters: ↑↓ select, / search, Enter edit, r reload, Esc close",
    ),
];
