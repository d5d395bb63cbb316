//! The ground station's link: `heli_protocol::link::Link` (the one UDP link driver of the
//! vehicle and the ground station) in the ground-station role, the only sockets here.
//!
//! `udpin:IP:PORT` binds there and serves every peer that has spoken recently (a vehicle
//! pushing to us, or MAVProxy's `--out`); `udpout:IP:PORT` pushes to a vehicle from an
//! ephemeral port (it must hear from us first: our heartbeat goes out at once). Frames go out
//! as MAVLink 2 with one sequence counter per destination, signed when a key is given.
//!
//! With a key, what arrives is verified too: a frame that is unsigned (RADIO_STATUS excepted:
//! radios inject it without the key) or whose signature, timestamp or stream is wrong is not
//! delivered; it is queued as a [`Refused`] for the link-quality figures. Unlike the vehicle,
//! the ground station accepts no unsigned HEARTBEAT: a stranger's heartbeat would otherwise
//! show a vehicle, its mode and its arming state that are not real.

use std::path::PathBuf;

use heli_protocol::endpoint::Endpoint;
use heli_protocol::{MavMessage, Outbound, SigningKey};

pub use heli_protocol::link::{
    Destination, Inbound, InboundMessage, Link, LinkConfig, Refusal, Refused,
};

use crate::model::Gcs;

/// Open every endpoint, sending as `system_id`/`component_id`, signing with `signing`, and
/// writing every frame sent and every frame received and admitted to `tlog` if given.
pub async fn open(
    endpoints: Vec<Endpoint>,
    system_id: u8,
    component_id: u8,
    signing: Option<SigningKey>,
    tlog: Option<PathBuf>,
) -> anyhow::Result<Link> {
    let mut cfg = LinkConfig::ground_station(endpoints, system_id, component_id);
    cfg.signing = signing;
    cfg.tlog = tlog;
    Link::bind(cfg).await
}

/// Send `msgs` to every peer, in order.
pub async fn send_all(link: &mut Link, msgs: Vec<MavMessage>) {
    for m in msgs {
        link.send(Destination::All, &Outbound::Message(m)).await;
    }
}

/// Hand what the link delivered to the core at `now`.
pub fn deliver(gcs: &mut Gcs, inbound: &Inbound, now: f64) {
    match &inbound.message {
        InboundMessage::Known(m) => gcs.receive(&inbound.header, m, now),
        InboundMessage::Undecoded { msg_id } => {
            gcs.receive_undecoded(&inbound.header, *msg_id, now)
        }
        // Vehicle-role repairs; the ground-station role never produces them.
        InboundMessage::UnknownCommand { .. }
        | InboundMessage::InvalidEnum { .. }
        | InboundMessage::UndecodableMissionItem { .. } => {}
    }
}

/// Count a frame refused under signing in the core.
pub fn refused(gcs: &mut Gcs, r: &Refused) {
    gcs.refused(&r.header, r.refusal == Refusal::Unsigned);
}

#[cfg(test)]
mod tests {
    use super::*;
    use heli_protocol::Encoder;
    use heli_protocol::dialect::HEARTBEAT_DATA;
    use std::time::Duration;
    use tokio::net::UdpSocket;

    fn key(b: u8) -> SigningKey {
        SigningKey::from_bytes([b; 32])
    }

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
    }

    #[tokio::test]
    async fn signed_link_delivers_good_frames_queues_refused_and_logs_sent() {
        let dir = std::env::temp_dir().join(format!("heli-gcs-link-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let log = dir.join("gcs.tlog");
        let mut link = open(
            vec![Endpoint::UdpIn(([127, 0, 0, 1], 0).into())],
            255,
            190,
            Some(key(1)),
            Some(log.clone()),
        )
        .await
        .expect("opens");
        let addr = link.local_addrs()[0];
        let vehicle = UdpSocket::bind(("127.0.0.1", 0)).await.expect("bind");
        let now = heli_protocol::link::unix_time_us();
        let mut signed = Encoder::new(1, 1);
        signed.set_signing(Some(key(1)), 0);
        let mut stranger = Encoder::new(1, 1);
        stranger.set_signing(Some(key(7)), 0);
        let hb = Outbound::Message(heartbeat());
        let mut datagram = Encoder::new(1, 1).encode(&hb, 0, now).expect("encodes");
        datagram.extend(stranger.encode(&hb, 1, now).expect("encodes"));
        datagram.extend(signed.encode(&hb, 2, now).expect("encodes"));
        vehicle.send_to(&datagram, addr).await.expect("send");
        let got = link.recv_within(Duration::from_secs(5)).await;
        assert_eq!(got.len(), 1, "only the correctly signed frame is delivered");
        assert_eq!(got[0].header.sequence, 2);
        let why: Vec<Refusal> = link.take_refused().iter().map(|r| r.refusal).collect();
        assert_eq!(why, vec![Refusal::Unsigned, Refusal::BadSignature]);
        assert!(link.take_refused().is_empty(), "taken once");
        // The vehicle is now a peer: what we send reaches it, each with its own sequence.
        send_all(&mut link, vec![heartbeat(), heartbeat()]).await;
        let mut buf = [0u8; 512];
        for seq in 0..2u8 {
            let (n, _) = tokio::time::timeout(Duration::from_secs(5), vehicle.recv_from(&mut buf))
                .await
                .expect("within the bound")
                .expect("recv");
            let frames = heli_protocol::parse_datagram(&buf[..n]);
            let f = frames[0].as_ref().expect("parses");
            assert!(f.signed);
            assert_eq!(f.header.sequence, seq);
        }
        link.flush().await;
        let stats = link.stats();
        assert_eq!(stats.dropped_unsigned, 1);
        assert_eq!(stats.dropped_bad_signature, 1);
        assert_eq!(stats.tlog_records, 3, "one received, two sent");
        let bytes = std::fs::read(&log).expect("log written");
        assert!(!bytes.is_empty());
        std::fs::remove_dir_all(&dir).ok();
    }
}
