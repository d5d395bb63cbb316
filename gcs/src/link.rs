//! The ground station's UDP link: the only module that owns sockets.
//!
//! `udpin:IP:PORT` binds there and serves every peer that has spoken recently (a vehicle
//! pushing to us, or MAVProxy's `--out`); `udpout:IP:PORT` pushes to a vehicle from an
//! ephemeral port (it must hear from us first: our heartbeat goes out at once). Each datagram
//! is parsed on its own by `heli_protocol::parse_datagram`; frames go out as MAVLink 2 with
//! one sequence counter per socket, signed when a key is given.
//!
//! With a key, what arrives is verified too ([`ReceiveCheck`]): a frame that is unsigned
//! (RADIO_STATUS excepted: radios inject it without the key) or whose signature, timestamp or
//! stream is wrong is not delivered; it is queued as a [`Refused`] for the link-quality
//! figures. Unlike the vehicle, the ground station accepts no unsigned HEARTBEAT: a stranger's
//! heartbeat would otherwise show a vehicle, its mode and its arming state that are not real.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use heli_protocol::endpoint::Endpoint;
use heli_protocol::signing::{SignatureError, Verifier, signing_timestamp};
use heli_protocol::{DecodeError, Encoder, Frame, MavHeader, MavMessage, Outbound, SigningKey};
use tokio::net::UdpSocket;
use tokio::sync::mpsc;

/// A udpin peer silent this long is no longer sent to.
pub const PEER_TIMEOUT: Duration = Duration::from_secs(10);
/// Most udpin peers served at once (bounds the table against spoofed sources).
const MAX_PEERS: usize = 32;
/// Refused frames queued for the model at most between two `take_refused` (beyond that they
/// are only counted in [`Link::refused_total`]).
const MAX_REFUSED_QUEUE: usize = 4096;
/// RADIO_STATUS: accepted unsigned under signing (a radio injects it without the key).
const RADIO_STATUS: u32 = 109;

/// Why a received frame was refused under signing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// No signature (MAVLink 1, or MAVLink 2 unsigned).
    Unsigned,
    /// Wrong signature, replayed or stale timestamp.
    BadSignature,
}

/// A frame refused under signing, for the link-quality figures (never for the model: the
/// sender's ids are only a claim).
#[derive(Debug, Clone, PartialEq)]
pub struct Refused {
    /// The ids the frame claims.
    pub header: MavHeader,
    /// Message id.
    pub msg_id: u32,
    /// Why.
    pub refusal: Refusal,
}

/// A frame that crossed the link, as a log records it.
#[derive(Debug, Clone, Copy)]
pub struct Wire<'a> {
    /// Message id.
    pub msg_id: u32,
    /// The whole frame (a log strips the signature).
    pub raw: &'a [u8],
    /// Wall-clock time, µs since the Unix epoch.
    pub unix_us: u64,
}

/// A frame sent (the bytes of the first socket it went out on; other sockets carry the same
/// message with their own sequence number).
#[derive(Debug, Clone, PartialEq)]
pub struct Sent {
    /// Message id.
    pub msg_id: u32,
    /// The frame.
    pub raw: Vec<u8>,
    /// Wall-clock send time, µs since the Unix epoch.
    pub unix_us: u64,
}

/// The receive side of signing: without a key everything passes; with one, only correctly
/// signed fresh frames (and unsigned RADIO_STATUS). Pure: time is an argument.
#[derive(Debug, Default)]
pub struct ReceiveCheck {
    key: Option<SigningKey>,
    verifier: Verifier,
}

impl ReceiveCheck {
    /// A check for `key` (`None`: accept everything).
    pub fn new(key: Option<SigningKey>) -> ReceiveCheck {
        ReceiveCheck {
            key,
            verifier: Verifier::new(),
        }
    }

    /// Whether `frame`, received at `unix_us`, may be delivered.
    pub fn check(&mut self, frame: &Frame, unix_us: u64) -> Result<(), Refusal> {
        let Some(key) = &self.key else {
            return Ok(());
        };
        if !frame.signed {
            return if frame.msg_id == RADIO_STATUS {
                Ok(())
            } else {
                Err(Refusal::Unsigned)
            };
        }
        self.verifier
            .verify(key, frame, signing_timestamp(unix_us))
            .map_err(|e| match e {
                SignatureError::Unsigned => Refusal::Unsigned,
                _ => Refusal::BadSignature,
            })
    }
}

/// One frame received.
#[derive(Debug, Clone)]
pub struct Received {
    /// Sender ids and sequence.
    pub header: MavHeader,
    /// Message id.
    pub msg_id: u32,
    /// The typed message, or why it did not decode.
    pub message: Result<MavMessage, DecodeError>,
    /// The whole frame as received.
    pub raw: Vec<u8>,
    /// Wall-clock receive time, µs since the Unix epoch (for .tlog records).
    pub unix_us: u64,
}

#[derive(Debug)]
struct Sock {
    socket: Arc<UdpSocket>,
    endpoint: Endpoint,
    peers: Vec<(SocketAddr, Instant)>,
    sequence: u8,
}

/// The open link.
#[derive(Debug)]
pub struct Link {
    socks: Vec<Sock>,
    encoder: Encoder,
    rx: mpsc::Receiver<(usize, SocketAddr, Vec<u8>)>,
    check: ReceiveCheck,
    refused: Vec<Refused>,
    refused_total: u64,
}

/// Wall clock, µs since the Unix epoch.
pub fn unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

impl Link {
    /// Open every endpoint, sending as `system_id`/`component_id`.
    pub async fn open(
        endpoints: &[Endpoint],
        system_id: u8,
        component_id: u8,
        signing: Option<SigningKey>,
    ) -> anyhow::Result<Link> {
        let (tx, rx) = mpsc::channel(1024);
        let mut socks = Vec::new();
        for (i, ep) in endpoints.iter().enumerate() {
            let socket = match ep {
                Endpoint::UdpIn(addr) => UdpSocket::bind(addr)
                    .await
                    .with_context(|| format!("cannot listen on {ep}"))?,
                Endpoint::UdpOut(addr) => {
                    let any: SocketAddr = if addr.is_ipv4() {
                        ([0, 0, 0, 0], 0).into()
                    } else {
                        (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
                    };
                    UdpSocket::bind(any)
                        .await
                        .with_context(|| format!("cannot open a socket for {ep}"))?
                }
            };
            let socket = Arc::new(socket);
            let reader = socket.clone();
            let tx = tx.clone();
            tokio::spawn(async move {
                let mut buf = vec![0u8; 65536];
                // Ends when the link (the receiver) is dropped; a receive error on UDP is
                // per-datagram (e.g. ICMP port unreachable), so it is skipped, not fatal.
                loop {
                    match reader.recv_from(&mut buf).await {
                        Ok((n, from)) => {
                            if tx.send((i, from, buf[..n].to_vec())).await.is_err() {
                                break;
                            }
                        }
                        Err(_) => tokio::time::sleep(Duration::from_millis(10)).await,
                    }
                }
            });
            socks.push(Sock {
                socket,
                endpoint: *ep,
                peers: Vec::new(),
                sequence: 0,
            });
        }
        let mut encoder = Encoder::new(system_id, component_id);
        encoder.set_signing(signing.clone(), 0);
        Ok(Link {
            socks,
            encoder,
            rx,
            check: ReceiveCheck::new(signing),
            refused: Vec::new(),
            refused_total: 0,
        })
    }

    /// The local address of the first socket (a udpin on port 0 learns its port here).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socks.first().and_then(|s| s.socket.local_addr().ok())
    }

    /// Frames refused under signing since the last call (for link quality).
    pub fn take_refused(&mut self) -> Vec<Refused> {
        std::mem::take(&mut self.refused)
    }

    /// Frames refused under signing since the link opened.
    pub fn refused_total(&self) -> u64 {
        self.refused_total
    }

    /// Send `msgs` to every peer of every socket; the frames that went out (one per message
    /// that had somewhere to go), for a log.
    pub async fn send(&mut self, msgs: &[MavMessage]) -> anyhow::Result<Vec<Sent>> {
        let now = Instant::now();
        let mut sent: Vec<Sent> = Vec::new();
        let mut logged = vec![false; msgs.len()];
        for sock in &mut self.socks {
            sock.peers
                .retain(|(_, t)| now.duration_since(*t) < PEER_TIMEOUT);
            let targets: Vec<SocketAddr> = match sock.endpoint {
                Endpoint::UdpOut(addr) => vec![addr],
                Endpoint::UdpIn(_) => sock.peers.iter().map(|p| p.0).collect(),
            };
            if targets.is_empty() {
                continue;
            }
            for (m, logged) in msgs.iter().zip(logged.iter_mut()) {
                let t_us = unix_us();
                let frame = self
                    .encoder
                    .encode(&Outbound::Message(m.clone()), sock.sequence, t_us)
                    .context("encoding a frame")?;
                sock.sequence = sock.sequence.wrapping_add(1);
                for t in &targets {
                    // A peer that went away answers with ICMP; that must not stop the others.
                    let _ = sock.socket.send_to(&frame, t).await;
                }
                if !*logged {
                    *logged = true;
                    sent.push(Sent {
                        msg_id: heli_protocol::mavlink::Message::message_id(m),
                        raw: frame,
                        unix_us: t_us,
                    });
                }
            }
        }
        Ok(sent)
    }

    /// The frames of the next datagram, waiting at most `timeout` (empty on timeout).
    pub async fn recv(&mut self, timeout: Duration) -> Vec<Received> {
        let Ok(Some((i, from, data))) = tokio::time::timeout(timeout, self.rx.recv()).await else {
            return Vec::new();
        };
        let unix_us = unix_us();
        let mut out = Vec::new();
        for f in heli_protocol::parse_datagram(&data)
            .into_iter()
            .filter_map(Result::ok)
        {
            if let Err(refusal) = self.check.check(&f, unix_us) {
                self.refused_total += 1;
                if self.refused.len() < MAX_REFUSED_QUEUE {
                    self.refused.push(Refused {
                        header: f.header,
                        msg_id: f.msg_id,
                        refusal,
                    });
                }
                continue;
            }
            out.push(Received {
                header: f.header,
                msg_id: f.msg_id,
                message: f.message,
                raw: f.raw,
                unix_us,
            });
        }
        // Only a sender with at least one accepted frame becomes a peer (under signing: one
        // that proved the key), so a stranger cannot make us send to it.
        if !out.is_empty()
            && let Some(sock) = self.socks.get_mut(i)
            && matches!(sock.endpoint, Endpoint::UdpIn(_))
        {
            let now = Instant::now();
            if let Some(p) = sock.peers.iter_mut().find(|p| p.0 == from) {
                p.1 = now;
            } else if sock.peers.len() < MAX_PEERS {
                sock.peers.push((from, now));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heli_protocol::dialect::{HEARTBEAT_DATA, RADIO_STATUS_DATA};

    const NOW_US: u64 = 1_800_000_000_000_000;

    fn key(b: u8) -> SigningKey {
        SigningKey::from_bytes([b; 32])
    }

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
    }

    /// The one frame of `msg` from the vehicle (1/1), signed with `signer` if given.
    fn frame(msg: MavMessage, signer: Option<SigningKey>, seq: u8, unix_us: u64) -> Frame {
        let mut enc = Encoder::new(1, 1);
        enc.set_signing(signer, 0);
        let bytes = enc
            .encode(&Outbound::Message(msg), seq, unix_us)
            .expect("encodes");
        heli_protocol::parse_datagram(&bytes)
            .remove(0)
            .expect("parses")
    }

    #[test]
    fn without_a_key_everything_is_delivered() {
        let mut c = ReceiveCheck::new(None);
        assert_eq!(
            c.check(&frame(heartbeat(), None, 0, NOW_US), NOW_US),
            Ok(())
        );
        assert_eq!(
            c.check(&frame(heartbeat(), Some(key(9)), 1, NOW_US), NOW_US),
            Ok(())
        );
    }

    #[test]
    fn gcs_with_a_key_refuses_unsigned_vehicle_heartbeats() {
        let mut c = ReceiveCheck::new(Some(key(1)));
        assert_eq!(
            c.check(&frame(heartbeat(), None, 0, NOW_US), NOW_US),
            Err(Refusal::Unsigned)
        );
        // A radio's RADIO_STATUS is the one unsigned message taken.
        let radio = MavMessage::RADIO_STATUS(RADIO_STATUS_DATA::default());
        assert_eq!(c.check(&frame(radio, None, 1, NOW_US), NOW_US), Ok(()));
    }

    #[test]
    fn gcs_refuses_wrong_key_and_replays_and_takes_good_frames() {
        let mut c = ReceiveCheck::new(Some(key(1)));
        assert_eq!(
            c.check(&frame(heartbeat(), Some(key(2)), 0, NOW_US), NOW_US),
            Err(Refusal::BadSignature)
        );
        let good = frame(heartbeat(), Some(key(1)), 1, NOW_US);
        assert_eq!(c.check(&good, NOW_US), Ok(()));
        assert_eq!(c.check(&good, NOW_US), Err(Refusal::BadSignature), "replay");
        let later = frame(heartbeat(), Some(key(1)), 2, NOW_US + 1000);
        assert_eq!(c.check(&later, NOW_US + 1000), Ok(()));
        // A forged frame did not poison the stream for the good ones that follow.
        let forged = frame(heartbeat(), Some(key(3)), 3, NOW_US + 5000);
        assert_eq!(c.check(&forged, NOW_US + 5000), Err(Refusal::BadSignature));
        let next = frame(heartbeat(), Some(key(1)), 4, NOW_US + 2000);
        assert_eq!(c.check(&next, NOW_US + 2000), Ok(()));
    }

    #[test]
    fn a_new_stream_a_minute_stale_is_refused() {
        let mut c = ReceiveCheck::new(Some(key(1)));
        let old = frame(heartbeat(), Some(key(1)), 0, NOW_US - 120_000_000);
        assert_eq!(c.check(&old, NOW_US), Err(Refusal::BadSignature));
    }

    #[tokio::test]
    async fn signed_link_delivers_good_frames_queues_refused_and_reports_sent() {
        let mut link = Link::open(
            &[Endpoint::UdpIn(([127, 0, 0, 1], 0).into())],
            255,
            190,
            Some(key(1)),
        )
        .await
        .expect("opens");
        let addr = link.local_addr().expect("bound");
        let vehicle = UdpSocket::bind(("127.0.0.1", 0)).await.expect("bind");
        let now = unix_us();
        let mut signed = Encoder::new(1, 1);
        signed.set_signing(Some(key(1)), 0);
        let mut stranger = Encoder::new(1, 1);
        stranger.set_signing(Some(key(7)), 0);
        let mut datagram = Encoder::new(1, 1)
            .encode(&Outbound::Message(heartbeat()), 0, now)
            .expect("encodes");
        datagram.extend(
            stranger
                .encode(&Outbound::Message(heartbeat()), 1, now)
                .expect("encodes"),
        );
        datagram.extend(
            signed
                .encode(&Outbound::Message(heartbeat()), 2, now)
                .expect("encodes"),
        );
        vehicle.send_to(&datagram, addr).await.expect("send");
        let got = link.recv(Duration::from_secs(5)).await;
        assert_eq!(got.len(), 1, "only the correctly signed frame is delivered");
        assert_eq!(got[0].header.sequence, 2);
        let refused = link.take_refused();
        let why: Vec<Refusal> = refused.iter().map(|r| r.refusal).collect();
        assert_eq!(why, vec![Refusal::Unsigned, Refusal::BadSignature]);
        assert_eq!(link.refused_total(), 2);
        assert!(link.take_refused().is_empty(), "taken once");
        // The vehicle is now a peer: what we send reaches it and is reported for the log.
        let sent = link.send(&[heartbeat(), heartbeat()]).await.expect("sends");
        assert_eq!(sent.len(), 2);
        assert!(sent.iter().all(|s| s.msg_id == 0 && s.unix_us > 0));
        let mut buf = [0u8; 512];
        let (n, _) = tokio::time::timeout(Duration::from_secs(5), vehicle.recv_from(&mut buf))
            .await
            .expect("within the bound")
            .expect("recv");
        assert_eq!(&buf[..n], sent[0].raw.as_slice());
    }
}
