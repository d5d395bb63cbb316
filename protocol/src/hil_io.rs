//! Blocking transports for the HIL link (feature `io`): UDP and serial, the two ways a plant
//! is reached. The simulator serves one; the vehicle's HIL plant opens the other end.
//!
//! Blocking on purpose: the lockstep round trip is one datagram each way, and a thread that
//! sleeps in `recv` wakes fastest (no executor hop). Every wait takes a timeout.
//!
//! Endpoint syntax: `udpin:IP:PORT` (bind, answer whoever sent), `udpout:IP:PORT` (send to a
//! fixed peer), `serial:PATH:BAUD` (e.g. `serial:/dev/ttyUSB0:921600`).

use crate::MavMessage;
use crate::endpoint::{Endpoint, EndpointError};
use crate::frame::parse_datagram;
use crate::hil::{Deframer, FrameWriter};
use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::str::FromStr;
use std::time::{Duration, Instant};

/// Where the HIL link goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HilEndpoint {
    /// UDP, as for the ground-station links.
    Udp(Endpoint),
    /// A serial port at a baud rate.
    Serial {
        /// Device path.
        path: String,
        /// Baud rate.
        baud: u32,
    },
}

/// Why a HIL endpoint was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HilEndpointError {
    /// A bad UDP address.
    #[error("{0}; a HIL link may also be serial:PATH:BAUD")]
    Udp(#[from] EndpointError),
    /// `serial:` without a usable path and baud rate.
    #[error("HIL link {0:?}: expected serial:PATH:BAUD with a baud rate from 1200 to 4000000")]
    Serial(String),
}

impl FromStr for HilEndpoint {
    type Err = HilEndpointError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        if let Some(rest) = t.strip_prefix("serial:") {
            let bad = || HilEndpointError::Serial(s.to_owned());
            let (path, baud) = rest.rsplit_once(':').ok_or_else(bad)?;
            let baud: u32 = baud.parse().map_err(|_| bad())?;
            if path.is_empty() || !(1200..=4_000_000).contains(&baud) {
                return Err(bad());
            }
            return Ok(Self::Serial {
                path: path.to_owned(),
                baud,
            });
        }
        Ok(Self::Udp(t.parse()?))
    }
}

impl std::fmt::Display for HilEndpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Udp(e) => write!(f, "{e}"),
            Self::Serial { path, baud } => write!(f, "serial:{path}:{baud}"),
        }
    }
}

/// One message received on the HIL port and who sent it.
#[derive(Debug, Clone)]
pub struct HilMessage {
    /// Sender's system id.
    pub system_id: u8,
    /// Sender's component id.
    pub component_id: u8,
    /// The message.
    pub message: MavMessage,
    /// The UDP address it came from (`None` on serial).
    pub from: Option<SocketAddr>,
}

enum Transport {
    Udp {
        socket: UdpSocket,
        /// udpout: the fixed peer; udpin: the last sender.
        peer: Option<SocketAddr>,
        fixed: bool,
    },
    Serial {
        port: Box<dyn serialport::SerialPort>,
        deframer: Deframer,
    },
}

/// An open HIL link.
pub struct HilPort {
    transport: Transport,
    writer: FrameWriter,
    buf: Vec<u8>,
}

impl std::fmt::Debug for HilPort {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HilPort")
            .field("local", &self.local_addr())
            .finish_non_exhaustive()
    }
}

impl HilPort {
    /// Open `ep`, sending as `system_id`/`component_id`.
    pub fn open(ep: &HilEndpoint, system_id: u8, component_id: u8) -> io::Result<Self> {
        let transport = match ep {
            HilEndpoint::Udp(Endpoint::UdpIn(addr)) => Transport::Udp {
                socket: UdpSocket::bind(addr)?,
                peer: None,
                fixed: false,
            },
            HilEndpoint::Udp(Endpoint::UdpOut(addr)) => {
                let local: SocketAddr = if addr.is_ipv4() {
                    ([0, 0, 0, 0], 0).into()
                } else {
                    (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
                };
                Transport::Udp {
                    socket: UdpSocket::bind(local)?,
                    peer: Some(*addr),
                    fixed: true,
                }
            }
            HilEndpoint::Serial { path, baud } => {
                let port = serialport::new(path, *baud)
                    .timeout(Duration::from_millis(10))
                    .open()
                    .map_err(|e| io::Error::other(format!("serial port {path}: {e}")))?;
                Transport::Serial {
                    port,
                    deframer: Deframer::new(),
                }
            }
        };
        Ok(Self {
            transport,
            writer: FrameWriter::new(system_id, component_id),
            buf: vec![0; 2048],
        })
    }

    /// The bound UDP address (`None` on serial).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        match &self.transport {
            Transport::Udp { socket, .. } => socket.local_addr().ok(),
            Transport::Serial { .. } => None,
        }
    }

    /// Send `m` to `to`, or to the link's peer when `None` (udpin before anyone spoke: the
    /// message is dropped, as there is nobody to send to).
    pub fn send(&mut self, m: MavMessage, to: Option<SocketAddr>) -> io::Result<()> {
        let frame = self.writer.frame(m);
        match &mut self.transport {
            Transport::Udp { socket, peer, .. } => match to.or(*peer) {
                Some(a) => socket.send_to(&frame, a).map(|_| ()),
                None => Ok(()),
            },
            Transport::Serial { port, .. } => port.write_all(&frame),
        }
    }

    /// Wait up to `timeout` for at least one message; returns all that arrived together
    /// (empty on timeout). Undecodable bytes are skipped.
    pub fn recv(&mut self, timeout: Duration) -> io::Result<Vec<HilMessage>> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline
                .saturating_duration_since(Instant::now())
                .max(Duration::from_micros(1));
            let got = self.recv_once(left)?;
            if !got.is_empty() || Instant::now() >= deadline {
                return Ok(got);
            }
        }
    }

    fn recv_once(&mut self, wait: Duration) -> io::Result<Vec<HilMessage>> {
        match &mut self.transport {
            Transport::Udp {
                socket,
                peer,
                fixed,
            } => {
                socket.set_read_timeout(Some(wait))?;
                let (n, from) = match socket.recv_from(&mut self.buf) {
                    Ok(x) => x,
                    Err(e) if is_timeout(&e) || e.kind() == io::ErrorKind::ConnectionRefused => {
                        return Ok(Vec::new());
                    }
                    Err(e) => return Err(e),
                };
                if !*fixed {
                    *peer = Some(from);
                }
                Ok(parse_datagram(&self.buf[..n])
                    .into_iter()
                    .filter_map(|f| {
                        let f = f.ok()?;
                        Some(HilMessage {
                            system_id: u8::try_from(f.header.system_id).unwrap_or(0),
                            component_id: f.header.component_id,
                            message: f.message.ok()?,
                            from: Some(from),
                        })
                    })
                    .collect())
            }
            Transport::Serial { port, deframer } => {
                port.set_timeout(wait)
                    .map_err(|e| io::Error::other(e.to_string()))?;
                let n = match port.read(&mut self.buf) {
                    Ok(n) => n,
                    Err(e) if is_timeout(&e) => return Ok(Vec::new()),
                    Err(e) => return Err(e),
                };
                Ok(deframer
                    .push(&self.buf[..n])
                    .into_iter()
                    .map(|(s, c, m)| HilMessage {
                        system_id: s,
                        component_id: c,
                        message: m,
                        from: None,
                    })
                    .collect())
            }
        }
    }
}

fn is_timeout(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hil::{HilCommand, PLANT_COMPONENT_ID};

    #[test]
    fn endpoints_parse_with_clear_errors() {
        assert_eq!(
            "serial:/dev/ttyUSB0:921600".parse::<HilEndpoint>(),
            Ok(HilEndpoint::Serial {
                path: "/dev/ttyUSB0".into(),
                baud: 921_600
            })
        );
        assert!(matches!(
            "udpout:127.0.0.1:5760".parse::<HilEndpoint>(),
            Ok(HilEndpoint::Udp(Endpoint::UdpOut(_)))
        ));
        for bad in [
            "serial:/dev/tty",
            "serial::9600",
            "serial:/dev/x:12",
            "tcp:1:2",
        ] {
            let e = bad.parse::<HilEndpoint>().expect_err(bad).to_string();
            assert!(e.contains("serial:PATH:BAUD"), "{e}");
        }
    }

    #[test]
    fn udp_ports_talk_both_ways_on_loopback() {
        let mut a = HilPort::open(&"udpin:127.0.0.1:0".parse().unwrap(), 1, 25).unwrap();
        let addr = a.local_addr().unwrap();
        let mut b = HilPort::open(&format!("udpout:{addr}").parse().unwrap(), 1, 1).unwrap();
        let cmd = HilCommand {
            time_usec: 5,
            front: 1.0,
            back: 2.0,
            armed: false,
            lockstep: true,
        };
        b.send(cmd.to_message(), None).unwrap();
        let got = a.recv(Duration::from_secs(2)).unwrap();
        assert_eq!(got.len(), 1);
        assert_eq!(HilCommand::from_message(&got[0].message), Some(Ok(cmd)));
        a.send(cmd.to_message(), None).unwrap();
        let back = b.recv(Duration::from_secs(2)).unwrap();
        assert_eq!(back[0].component_id, PLANT_COMPONENT_ID);
        assert!(a.recv(Duration::from_millis(5)).unwrap().is_empty());
    }
}
