//! Screens rendered into ratatui's `TestBackend` from a scripted vehicle, and keys driving
//! the core.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use heli_protocol::angles::{Euler, quaternion_from_euler};
use heli_protocol::dialect::*;
use heli_protocol::param_id::encode_param_id;
use heli_protocol::{FlightMode, MavHeader, MavMessage};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

use super::*;
use crate::model::GcsConfig;

fn frame(sysid: u8, seq: u8, m: MavMessage) -> Input {
    Input::Frame(Box::new(crate::link::Inbound {
        peer: 0,
        header: MavHeader {
            system_id: u32::from(sysid),
            component_id: 1,
            sequence: seq,
        },
        message: crate::link::InboundMessage::Known(m),
        signed: false,
    }))
}

fn key(c: char) -> Input {
    Input::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
}

fn code(c: KeyCode) -> Input {
    Input::Key(KeyEvent::new(c, KeyModifiers::NONE))
}

fn heartbeat(mode: FlightMode, armed: bool) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: mode.custom_mode(),
        mavtype: MavType::MAV_TYPE_HELICOPTER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
        base_mode: heli_protocol::mode::base_mode(armed),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn telemetry(sysid: u8, t: f64, elev: f64) -> Vec<Input> {
    let mut actuator = [0.0f32; 32];
    actuator[0] = 2.5;
    actuator[1] = 1.75;
    vec![
        frame(
            sysid,
            (t * 10.0) as u8,
            MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: (t * 1000.0) as u32,
                roll: elev as f32,
                pitch: 0.05,
                yaw: 0.5,
                ..Default::default()
            }),
        ),
        frame(
            sysid,
            (t * 10.0) as u8 + 1,
            MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                q: quaternion_from_euler(Euler::from_helicopter(0.2, 0.0, 0.5)),
                ..Default::default()
            }),
        ),
        frame(
            sysid,
            (t * 10.0) as u8 + 2,
            MavMessage::ACTUATOR_OUTPUT_STATUS(ACTUATOR_OUTPUT_STATUS_DATA {
                time_usec: 0,
                active: 2,
                actuator,
            }),
        ),
        frame(
            sysid,
            (t * 10.0) as u8 + 3,
            MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                time_boot_ms: 0,
                value: 0.125,
                name: "ZETA_E".into(),
            }),
        ),
    ]
}

fn screen(terminal: &Terminal<TestBackend>) -> String {
    let buf = terminal.backend().buffer();
    let mut s = String::new();
    for y in 0..buf.area.height {
        for x in 0..buf.area.width {
            s.push_str(buf[(x, y)].symbol());
        }
        s.push('\n');
    }
    s
}

struct Rig {
    terminal: Terminal<TestBackend>,
    app: App,
    gcs: Gcs,
}

impl Rig {
    fn new() -> Rig {
        Rig {
            terminal: Terminal::new(TestBackend::new(140, 44)).expect("terminal"),
            app: App::default(),
            gcs: Gcs::new(GcsConfig::default(), 0.0),
        }
    }

    fn step(&mut self, inputs: Vec<Input>, now: f64) -> Control {
        step(
            &mut self.terminal,
            &mut self.app,
            &mut self.gcs,
            inputs,
            now,
            true,
        )
        .expect("draws")
    }

    fn screen(&self) -> String {
        screen(&self.terminal)
    }
}

#[test]
fn waiting_screen_then_live_vehicle() {
    let mut r = Rig::new();
    r.step(vec![], 0.0);
    assert!(
        r.screen().contains("No vehicle heard yet"),
        "{}",
        r.screen()
    );
    let mut inputs = vec![frame(1, 0, heartbeat(FlightMode::Track, true))];
    inputs.extend(telemetry(1, 0.5, 0.1745));
    r.step(inputs, 0.5);
    let s = r.screen();
    for want in [
        "Vehicle 1",
        "TRACK",
        "ARMED",
        "ε elev",
        "10.00",
        "11.46",
        "F_f 2.500 N",
        "ζ_e 0.1250",
    ] {
        assert!(s.contains(want), "missing {want:?} in\n{s}");
    }
    assert!(s.contains("Travel ψ vs reference"), "{s}");
    // Telemetry changes, and so does the screen.
    r.step(telemetry(1, 1.0, 0.0873), 1.0);
    assert!(r.screen().contains("5.00"), "{}", r.screen());
    // A dead link shows as lost.
    r.step(vec![], 5.0);
    assert!(r.screen().contains("LOST"), "{}", r.screen());
}

#[test]
fn weights_are_split_by_the_layout_the_vehicle_sends() {
    use heli_protocol::telemetry::weights::{Layout, messages};
    let mut r = Rig::new();
    // it2 with the gravity weight on elevation: 26 + 25 + 25 = 76 weights, all non-zero.
    let w: Vec<f64> = (0..76).map(|k| 1.0 + f64::from(k)).collect();
    let layout = Layout::new([26, 25, 25]);
    let mut inputs = vec![frame(1, 0, heartbeat(FlightMode::Track, true))];
    for (i, m) in messages(&layout, &w, 0).into_iter().enumerate() {
        inputs.push(frame(1, i as u8 + 1, MavMessage::DEBUG_FLOAT_ARRAY(m)));
    }
    r.step(inputs, 0.1);
    let s = r.screen();
    let bars = |axis: &str| {
        let line = s
            .lines()
            .find(|l| l.contains(&format!("  {axis} ")))
            .unwrap_or_else(|| panic!("no {axis} weights line in\n{s}"));
        line.chars().filter(|c| ('▁'..='█').contains(c)).count()
    };
    assert!(s.contains("weights 76"), "{s}");
    assert_eq!([bars("ε"), bars("θ"), bars("ψ")], [26, 25, 25], "{s}");
}

#[test]
fn arming_asks_first_and_then_sends_the_command() {
    let mut r = Rig::new();
    r.step(
        vec![frame(1, 0, heartbeat(FlightMode::Standby, false))],
        0.0,
    );
    r.gcs.take_outgoing();
    r.step(vec![key('a')], 0.1);
    assert!(r.screen().contains("Arm vehicle 1?"), "{}", r.screen());
    assert!(
        r.gcs
            .take_outgoing()
            .iter()
            .all(|m| !matches!(m, MavMessage::COMMAND_LONG(_)))
    );
    r.step(vec![key('n')], 0.2);
    assert!(r.screen().contains("cancelled"));
    r.step(vec![key('a'), key('y')], 0.3);
    let sent = r.gcs.take_outgoing();
    assert!(sent.iter().any(|m| matches!(m, MavMessage::COMMAND_LONG(c)
        if c.command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM && c.param1 == 1.0)));
    // The refusal and its reason reach the status line.
    r.step(
        vec![
            frame(
                1,
                1,
                MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                    severity: MavSeverity::MAV_SEVERITY_WARNING,
                    text: "ARM refused: moving (0.50 rad/s)".into(),
                    ..Default::default()
                }),
            ),
            frame(
                1,
                2,
                MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                    result: MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
                    target_system: 255,
                    target_component: 190,
                    ..Default::default()
                }),
            ),
        ],
        0.4,
    );
    let s = r.screen();
    assert!(s.contains("TEMPORARILY_REJECTED"), "{s}");
    assert!(
        s.contains("ARM refused: moving"),
        "log pane and status: {s}"
    );
}

#[test]
fn help_mode_menu_and_setpoint_nudges() {
    let mut r = Rig::new();
    let mut inputs = vec![frame(1, 0, heartbeat(FlightMode::Hold, true))];
    inputs.extend(telemetry(1, 0.1, 0.0));
    r.step(inputs, 0.1);
    r.step(vec![key('?')], 0.2);
    assert!(
        r.screen().contains("nudge the elevation setpoint"),
        "{}",
        r.screen()
    );
    r.step(vec![key(' ')], 0.3);
    assert!(!r.screen().contains("nudge the elevation setpoint"));
    // Nudging outside TRACK is refused by the GCS itself, with the way out.
    r.step(vec![code(KeyCode::Up)], 0.4);
    assert!(
        r.screen().contains("setpoints need TRACK"),
        "{}",
        r.screen()
    );
    r.gcs.take_outgoing();
    r.step(vec![key('m'), key('t')], 0.5);
    assert!(
        r.gcs
            .take_outgoing()
            .iter()
            .any(|m| matches!(m, MavMessage::COMMAND_LONG(c)
        if c.command == MavCmd::MAV_CMD_DO_SET_MODE && c.param2 == 2.0))
    );
    r.step(vec![frame(1, 9, heartbeat(FlightMode::Track, true))], 0.6);
    r.step(vec![code(KeyCode::Up), code(KeyCode::Right)], 0.7);
    let sent = r.gcs.take_outgoing();
    let sp: Vec<_> = sent
        .iter()
        .filter_map(|m| match m {
            MavMessage::SET_ATTITUDE_TARGET(s) => Some(s),
            _ => None,
        })
        .collect();
    assert_eq!(sp.len(), 2);
    let e = heli_protocol::angles::euler_from_quaternion(sp[1].q).expect("unit");
    // From the reference (ε* = 0.2 rad = 11.46°, ψ* = 0.5 rad = 28.65°): +1°, +5°.
    assert!(
        (e.roll.to_degrees() - 12.459).abs() < 0.01,
        "{}",
        e.roll.to_degrees()
    );
    assert!(
        (e.yaw.to_degrees() - 33.648).abs() < 0.01,
        "{}",
        e.yaw.to_degrees()
    );
    // Typed setpoints: bad text is refused, good text sent.
    r.step(vec![key('s'), key('x'), code(KeyCode::Enter)], 0.8);
    r.step(
        vec![key('s'), key('9'), key('9'), code(KeyCode::Enter)],
        0.9,
    );
    assert!(r.screen().contains("type two numbers"), "{}", r.screen());
    r.gcs.take_outgoing();
    let typed: Vec<Input> = "5 -30"
        .chars()
        .map(key)
        .chain([code(KeyCode::Enter)])
        .collect();
    r.step([vec![key('s')], typed].concat(), 1.0);
    assert!(
        r.gcs
            .take_outgoing()
            .iter()
            .any(|m| matches!(m, MavMessage::SET_ATTITUDE_TARGET(_)))
    );
    assert_eq!(r.app.setpoint, Some((5.0, -30.0)));
    assert_eq!(r.step(vec![key('q')], 1.1), Control::Quit);
}

fn param_value(name: &str, v: f32, index: u16) -> MavMessage {
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: v,
        param_count: 2,
        param_index: index,
        param_id: encode_param_id(name).expect("id"),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}

#[test]
fn parameter_browser_shows_range_and_refusal() {
    let mut r = Rig::new();
    r.step(
        vec![frame(1, 0, heartbeat(FlightMode::Standby, false))],
        0.0,
    );
    r.gcs.take_outgoing();
    r.step(vec![key('p')], 0.1);
    let mut sent = r.gcs.take_outgoing();
    assert!(
        sent.iter()
            .any(|m| matches!(m, MavMessage::PARAM_REQUEST_LIST(_)))
    );
    r.step(
        vec![
            frame(1, 1, param_value("CTRL_TYPE", 0.0, 0)),
            frame(1, 2, param_value("REF_WN", 5.0, 1)),
        ],
        0.2,
    );
    let s = r.screen();
    assert!(s.contains("2 of 2 received"), "{s}");
    assert!(
        !s.contains("0.1 .. 50") && s.contains("downloading parameter metadata"),
        "no range before the vehicle's metadata arrives: {s}"
    );
    // The vehicle answers the metadata download (REQUEST_MESSAGE, then FTP).
    let mut vehicle = crate::model::metadata_tx::FakeVehicle::new(
        r#"{"version":1,"parameters":[{"name":"REF_WN","type":"Float",
           "shortDesc":"reference filter natural frequency omega_n","units":"rad/s",
           "min":0.1,"max":50,"default":4}]}"#,
    );
    for round in 0..200u8 {
        let answers: Vec<Input> = sent
            .iter()
            .filter_map(|m| vehicle.answer(m))
            .map(|m| frame(1, round, m))
            .collect();
        if answers.is_empty() {
            break;
        }
        r.step(answers, 0.2);
        sent = r.gcs.take_outgoing();
    }
    let s = r.screen();
    assert!(s.contains("0.1 .. 50"), "range of REF_WN shown: {s}");
    // Search, select, edit a value out of range.
    r.step(
        vec![key('/'), key('w'), key('n'), code(KeyCode::Enter)],
        0.3,
    );
    assert!(
        r.screen().contains("reference filter natural frequency"),
        "{}",
        r.screen()
    );
    let edit: Vec<Input> = [code(KeyCode::Enter)]
        .into_iter()
        .chain((0..3).map(|_| code(KeyCode::Backspace)))
        .chain("99".chars().map(key))
        .chain([code(KeyCode::Enter)])
        .collect();
    r.step(edit, 0.4);
    let sent = r.gcs.take_outgoing();
    assert!(
        sent.iter()
            .any(|m| matches!(m, MavMessage::PARAM_SET(p) if p.param_value == 99.0)),
        "{sent:?}"
    );
    r.step(
        vec![
            frame(
                1,
                3,
                MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                    severity: MavSeverity::MAV_SEVERITY_WARNING,
                    text: "REF_WN: 99 refused, range 0.1..50".into(),
                    ..Default::default()
                }),
            ),
            frame(1, 4, param_value("REF_WN", 5.0, 1)),
        ],
        0.5,
    );
    let s = r.screen();
    assert!(s.contains("value stays 5"), "{s}");
    assert!(s.contains("REF_WN: 99 refused"), "{s}");
    r.step(vec![code(KeyCode::Esc)], 0.6);
    assert!(!r.screen().contains("Parameters of vehicle"));
}

#[test]
fn fleet_selection_by_tab() {
    let mut r = Rig::new();
    r.step(
        vec![
            frame(1, 0, heartbeat(FlightMode::Hold, true)),
            frame(2, 0, heartbeat(FlightMode::Standby, false)),
        ],
        0.0,
    );
    let s = r.screen();
    assert!(s.contains("▶1 HOLD") && s.contains(" 2 STANDBY"), "{s}");
    r.step(vec![code(KeyCode::Tab)], 0.1);
    assert_eq!(r.app.selected, Some(2));
    assert!(r.screen().contains("Vehicle 2"));
    r.gcs.take_outgoing();
    r.step(vec![key('m'), key('h')], 0.2);
    let sent = r.gcs.take_outgoing();
    assert!(
        sent.iter()
            .any(|m| matches!(m, MavMessage::COMMAND_LONG(c) if c.target_system == 2))
    );
}
