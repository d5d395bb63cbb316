//! The tokio driver on real loopback sockets: binding, two peers, udpout, tlog file,
//! cancel-safe `recv`. Every wait is bounded.

use std::net::SocketAddr;
use std::time::Duration;

use crate::dialect::{HEARTBEAT_DATA, MavMessage};
use crate::{Encoder, Outbound, parse_datagram};
use tokio::net::UdpSocket;
use tokio::time::timeout;

use super::{Destination, InboundMessage, Link, LinkConfig};
use crate::endpoint::Endpoint;

const WAIT: Duration = Duration::from_secs(5);

fn loopback0() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

fn heartbeat(custom_mode: u32) -> Outbound {
    Outbound::Message(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode,
        ..Default::default()
    }))
}

async fn gcs_send(sock: &UdpSocket, to: SocketAddr, custom_mode: u32) {
    let bytes = Encoder::new(255, 190)
        .encode(&heartbeat(custom_mode), 0, 0)
        .expect("encodes");
    sock.send_to(&bytes, to).await.expect("loopback send");
}

async fn gcs_recv(sock: &UdpSocket) -> MavMessage {
    let mut buf = [0u8; 2048];
    let (n, _) = timeout(WAIT, sock.recv_from(&mut buf))
        .await
        .expect("datagram within the bound")
        .expect("loopback recv");
    let mut frames = parse_datagram(&buf[..n]);
    frames.remove(0).expect("a frame").message.expect("decodes")
}

#[tokio::test]
async fn serves_two_peers_and_a_udpout_target_and_logs() {
    let dir = std::env::temp_dir().join(format!("heli-link-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let tlog = dir.join("link.tlog");
    let target = UdpSocket::bind(loopback0()).await.expect("bind target");
    let mut cfg = LinkConfig::new(vec![
        Endpoint::UdpIn(loopback0()),
        Endpoint::UdpOut(target.local_addr().expect("addr")),
    ]);
    cfg.tlog = Some(tlog.clone());
    let mut link = Link::bind(cfg).await.expect("binds");
    let vehicle = link.local_addrs()[0];
    assert_ne!(vehicle.port(), 0);

    let a = UdpSocket::bind(loopback0()).await.expect("bind a");
    let b = UdpSocket::bind(loopback0()).await.expect("bind b");
    gcs_send(&a, vehicle, 11).await;
    gcs_send(&b, vehicle, 22).await;
    let mut peers = Vec::new();
    for _ in 0..2 {
        let i = timeout(WAIT, link.recv())
            .await
            .expect("inbound within the bound");
        assert!(matches!(
            i.message,
            InboundMessage::Known(MavMessage::HEARTBEAT(_))
        ));
        peers.push(i.peer);
    }
    assert_ne!(peers[0], peers[1]);
    assert_eq!(link.peer_addr(peers[0]), a.local_addr().ok());

    link.send(Destination::All, &heartbeat(7)).await;
    for s in [&target, &a, &b] {
        assert!(matches!(gcs_recv(s).await, MavMessage::HEARTBEAT(h) if h.custom_mode == 7));
    }
    link.send(Destination::Peer(peers[1]), &heartbeat(8)).await;
    assert!(matches!(gcs_recv(&b).await, MavMessage::HEARTBEAT(h) if h.custom_mode == 8));
    assert_eq!(link.stats().sent, 4);

    link.flush().await;
    let log = std::fs::read(&tlog).expect("tlog written");
    // 2 received + 2 sent records, each 8-byte time + a frame.
    let mut pos = 0;
    let mut records = 0;
    while pos < log.len() {
        let rest = &log[pos + 8..];
        let len = 12 + usize::from(rest[1]);
        assert!(parse_datagram(&rest[..len])[0].is_ok());
        pos += 8 + len;
        records += 1;
    }
    assert_eq!(records, 4);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn recv_is_cancel_safe() {
    let mut link = Link::bind(LinkConfig::new(vec![Endpoint::UdpIn(loopback0())]))
        .await
        .expect("binds");
    let vehicle = link.local_addrs()[0];
    // Nothing arrives: a timed-out recv loses nothing and leaves the link usable.
    assert!(
        timeout(Duration::from_millis(20), link.recv())
            .await
            .is_err()
    );
    let gcs = UdpSocket::bind(loopback0()).await.expect("bind");
    // Two frames in one datagram.
    let mut enc = Encoder::new(255, 190);
    let mut d = enc.encode(&heartbeat(1), 0, 0).expect("encodes");
    d.extend(enc.encode(&heartbeat(2), 1, 0).expect("encodes"));
    gcs.send_to(&d, vehicle).await.expect("send");
    let first = timeout(WAIT, link.recv()).await.expect("first");
    assert_eq!(first.header.sequence, 0);
    // The second is already queued: try_recv gets it without waiting.
    assert_eq!(link.try_recv().map(|i| i.header.sequence), Some(1));
    assert!(link.try_recv().is_none());
}

#[tokio::test]
async fn bind_refuses_broadcast_sysid_and_busy_ports() {
    let mut cfg = LinkConfig::new(vec![Endpoint::UdpIn(loopback0())]);
    cfg.system_id = 0;
    let err = Link::bind(cfg).await.expect_err("sysid 0");
    assert!(err.to_string().contains("broadcast"));
    let busy = UdpSocket::bind(loopback0()).await.expect("bind");
    let cfg = LinkConfig::new(vec![Endpoint::UdpIn(busy.local_addr().expect("addr"))]);
    let err = Link::bind(cfg).await.expect_err("port in use");
    assert!(format!("{err:#}").contains("udpin:127.0.0.1:"), "{err:#}");
}

#[tokio::test]
async fn tlog_write_failure_is_counted_once_and_the_link_keeps_sending() {
    // /dev/full accepts the open and fails every write with ENOSPC: the disk-full case.
    let target = UdpSocket::bind(loopback0()).await.expect("bind target");
    let mut cfg = LinkConfig::new(vec![Endpoint::UdpOut(target.local_addr().expect("addr"))]);
    cfg.tlog = Some("/dev/full".into());
    let mut link = Link::bind(cfg).await.expect("binds");
    assert!(link.logging());
    assert_eq!(link.stats().tlog_errors, 0);
    // More than the 64 KiB buffer of records, so the buffer reaches the device.
    for i in 0..5000u32 {
        link.send(Destination::All, &heartbeat(i)).await;
    }
    assert_eq!(
        link.stats().tlog_errors,
        1,
        "logging stops at the first failure"
    );
    assert_eq!(link.stats().sent, 5000);
    assert!(matches!(gcs_recv(&target).await, MavMessage::HEARTBEAT(_)));
}

#[cfg(target_os = "linux")]
#[tokio::test]
async fn datagrams_the_kernel_drops_are_counted() {
    let mut link = Link::bind(LinkConfig::new(vec![Endpoint::UdpIn(loopback0())]))
        .await
        .expect("binds");
    let to = link.local_addrs()[0];
    let gcs = UdpSocket::bind(loopback0()).await.expect("bind");
    // Far more than the queue (1024) and the kernel's receive buffer hold while the link
    // is not read: the kernel must drop some.
    let sent = 6000u64;
    let junk = [0x55u8; 1000];
    for _ in 0..sent {
        gcs.send_to(&junk, to).await.expect("loopback send");
    }
    // Drain until nothing more comes (bounded in passes and time).
    let mut last = u64::MAX;
    for _ in 0..500 {
        while link.try_recv().is_some() {}
        tokio::time::sleep(Duration::from_millis(10)).await;
        while link.try_recv().is_some() {}
        let now = link.stats().datagrams;
        if now == last {
            break;
        }
        last = now;
    }
    // The counter arrives with the next datagram that gets through.
    gcs_send(&gcs, to, 7).await;
    let got = link.recv_within(WAIT).await;
    assert_eq!(got.len(), 1, "the heartbeat after the flood");
    let s = link.stats();
    assert!(s.dropped_kernel > 0, "{s:?}");
    assert_eq!(
        s.datagrams + s.dropped_kernel,
        sent + 1,
        "every datagram is either received or counted as dropped: {s:?}"
    );
}
