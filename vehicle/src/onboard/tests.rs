//! The core's own guarantees: decisions applied in the call that made them, one armed state.

use super::*;
use crate::control::registry::ControllerKind;
use crate::link::InboundMessage;
use crate::params::ParamStore;
use heli_protocol::dialect::*;
use heli_protocol::param_id::encode_param_id;
use heli_protocol::{MavMessage, Outbound};

fn core_with(gains: Gains) -> VehicleCore {
    let setup = Setup::bare(ParamStore::new(gains), Persistence::File, 0);
    VehicleCore::new(setup, &PlantMeasurement::default()).expect("it2 builds")
}

fn from_gcs(msg: MavMessage) -> Inbound {
    Inbound::from_ground_station(1, InboundMessage::Known(msg))
}

fn texts(d: &Decided) -> Vec<String> {
    d.outbound
        .iter()
        .filter_map(|(_, o)| match o {
            Outbound::Message(MavMessage::STATUSTEXT(s)) => {
                let end = s.text.iter().position(|b| *b == 0).unwrap_or(s.text.len());
                Some(String::from_utf8_lossy(&s.text[..end]).into_owned())
            }
            _ => None,
        })
        .collect()
}

#[test]
fn a_refused_controller_switch_is_reported_in_the_same_call() {
    // Gains whose LQR cannot be built: switching to it must fail, and say so at once.
    let mut gains = Gains::default();
    gains.lqr.q = [0.0; 8];
    let mut core = core_with(gains);
    let lqr = ControllerKind::Lqr.index() as f32;
    let d = core.handle(
        &from_gcs(MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: lqr,
            target_system: 1,
            target_component: 1,
            param_id: encode_param_id("CTRL_TYPE").expect("name"),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })),
        0.01,
    );
    let said = texts(&d);
    assert!(
        said.iter()
            .any(|t| t.starts_with("controller switch failed")),
        "{said:?}"
    );
    assert_eq!(
        core.pilot().controller(),
        ControllerKind::It2,
        "the old controller flies on"
    );
    // The file write is asked for at the next tick, once, and its outcome releases the value.
    let out = core.step(&Inputs::default(), 0.01, 0.01);
    let saves = out.decided.requests.iter();
    assert_eq!(
        saves
            .filter(|r| matches!(r, Request::SaveParams(_)))
            .count(),
        1
    );
    let released = core.report(Report::Saved(Ok(())));
    assert!(
        released
            .outbound
            .iter()
            .any(|(_, o)| matches!(o, Outbound::Message(MavMessage::PARAM_VALUE(_))))
    );
}

#[test]
fn arming_is_the_modes_business_and_the_rotors_follow_in_the_same_tick() {
    let mut core = core_with(Gains::default());
    let m = PlantMeasurement::default();
    let input = Inputs {
        measurement: m,
        ..Default::default()
    };
    let mut k = 0;
    let mut tick = |core: &mut VehicleCore, inbound: &[Inbound]| {
        k += 1;
        let input = Inputs {
            inbound,
            ..input.clone()
        };
        core.step(&input, k as f64 * 0.01, 0.01)
    };
    for _ in 0..60 {
        assert_eq!(tick(&mut core, &[]).rotors, Rotors::Hold);
    }
    let arm = from_gcs(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 1.0,
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    let out = tick(&mut core, &[arm]);
    assert!(out.armed && core.armed());
    assert!(matches!(out.rotors, Rotors::Thrust { .. }));
    // A plant failure reported by the driver disarms in that call.
    let d = core.report(Report::PlantFailed(PlantError::Io("gone".into())));
    assert!(!core.armed());
    assert!(texts(&d).iter().any(|t| t.starts_with("plant failure")));
    assert_eq!(tick(&mut core, &[]).rotors, Rotors::Hold);
}
