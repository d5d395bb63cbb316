//! The tokio side of the link: sockets, reader tasks, the wall clock and the log file. All
//! decisions are made by [`LinkCore`]; this file only moves bytes.
//!
//! One reader task per socket forwards datagrams into a bounded channel (when the vehicle falls
//! behind, the kernel's socket buffer drops datagrams instead of our memory growing; those
//! drops are counted, see [`super::overflow`], into `LinkStats::dropped_kernel`). `recv`
//! only awaits that channel, and messages of a datagram already parsed wait in a queue, so
//! `recv` is cancel-safe: a `select!` that drops it loses nothing.

use std::collections::VecDeque;
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use crate::{Outbound, SigningKey};
use anyhow::Context;
use tokio::io::Interest;
use tokio::net::UdpSocket;
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::core::{Admitted, LinkCore, PlanBuf};
use super::overflow;
use super::tlog_file::TlogFile;
use super::{Destination, Inbound, LinkConfig, LinkStats, PeerId, Refused};
use crate::endpoint::Endpoint;

/// Datagrams queued between the reader tasks and `recv` at most.
const QUEUE: usize = 1024;
/// Largest UDP payload.
const MAX_DATAGRAM: usize = 65_536;
/// Pause after a socket receive error, so a persistent error cannot spin a core.
const ERROR_BACKOFF: Duration = Duration::from_millis(10);

/// Wall-clock time in µs since the Unix epoch: the clock of signing timestamps and `.tlog`
/// records (both conventions are wall time). 0 if the system clock is before 1970.
pub fn unix_time_us() -> u64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

/// The instant used for peer timeouts (tokio's clock, so paused-time tests control it).
fn now() -> Instant {
    tokio::time::Instant::now().into_std()
}

#[derive(Debug)]
struct Arrived {
    endpoint: usize,
    from: SocketAddr,
    bytes: Vec<u8>,
    /// The socket's kernel drop counter when this datagram was queued (SO_RXQ_OVFL), where
    /// the kernel tells it.
    kernel_drops: Option<u32>,
}

/// The UDP link of the vehicle or a ground station. See the module docs of [`super`].
#[derive(Debug)]
pub struct Link {
    core: LinkCore,
    sockets: Vec<Arc<UdpSocket>>,
    local_addrs: Vec<SocketAddr>,
    rx: mpsc::Receiver<Arrived>,
    readers: Vec<JoinHandle<()>>,
    pending: VecDeque<Inbound>,
    tlog: Option<TlogFile>,
    /// Reused for every datagram (its buffers keep their capacity).
    scratch: Admitted,
    /// Reused for every send.
    planned: PlanBuf,
    /// Each socket's latest kernel drop counter (datagrams its full receive buffer lost).
    kernel_drops: Vec<u32>,
}

impl Drop for Link {
    fn drop(&mut self) {
        for r in &self.readers {
            r.abort();
        }
    }
}

async fn reader(endpoint: usize, socket: Arc<UdpSocket>, tx: mpsc::Sender<Arrived>) {
    let mut buf = vec![0u8; MAX_DATAGRAM];
    let mut control = overflow::control_buffer();
    loop {
        let got = socket
            .async_io(Interest::READABLE, || {
                overflow::recv_from(&socket, &mut buf, &mut control)
            })
            .await;
        match got {
            Ok((n, from, kernel_drops)) => {
                let d = Arrived {
                    endpoint,
                    from,
                    bytes: buf[..n].to_vec(),
                    kernel_drops,
                };
                if tx.send(d).await.is_err() {
                    return; // the Link is gone
                }
            }
            Err(e) => {
                tracing::debug!("link endpoint {endpoint}: receive error: {e}");
                tokio::time::sleep(ERROR_BACKOFF).await;
            }
        }
    }
}

impl Link {
    /// Open every endpoint of `cfg` (udpin: bind its address; udpout: bind an ephemeral port)
    /// and the log file. Must be called inside a tokio runtime.
    pub async fn bind(cfg: LinkConfig) -> anyhow::Result<Link> {
        anyhow::ensure!(
            cfg.system_id != 0,
            "system id 0 is the broadcast address; use 1 to 255"
        );
        anyhow::ensure!(!cfg.endpoints.is_empty(), "no link endpoints given");
        let mut sockets = Vec::new();
        for e in &cfg.endpoints {
            let bind_to = match e {
                Endpoint::UdpIn(a) => *a,
                Endpoint::UdpOut(a) if a.is_ipv4() => SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0)),
                Endpoint::UdpOut(_) => SocketAddr::from((Ipv6Addr::UNSPECIFIED, 0)),
            };
            let s = UdpSocket::bind(bind_to)
                .await
                .with_context(|| format!("cannot open link {e} (bind {bind_to})"))?;
            if let Err(err) = overflow::enable(&s) {
                tracing::warn!("link {e}: datagrams the kernel drops will not be counted: {err}");
            }
            sockets.push(Arc::new(s));
        }
        let local_addrs = sockets
            .iter()
            .map(|s| s.local_addr())
            .collect::<Result<Vec<_>, _>>()
            .context("cannot read the link's local addresses")?;
        let tlog = cfg.tlog.as_deref().map(TlogFile::create).transpose()?;
        let (tx, rx) = mpsc::channel(QUEUE);
        let readers = sockets
            .iter()
            .enumerate()
            .map(|(i, s)| tokio::spawn(reader(i, s.clone(), tx.clone())))
            .collect();
        Ok(Link {
            core: LinkCore::new(&cfg),
            sockets,
            local_addrs,
            rx,
            readers,
            pending: VecDeque::new(),
            tlog,
            kernel_drops: vec![0; cfg.endpoints.len()],
            scratch: Admitted::default(),
            planned: PlanBuf::default(),
        })
    }

    /// The bound address of each endpoint, in configuration order (udpin with port 0 shows
    /// the port it got).
    pub fn local_addrs(&self) -> &[SocketAddr] {
        &self.local_addrs
    }

    fn absorb(&mut self, d: Arrived) {
        if let (Some(n), Some(last)) = (d.kernel_drops, self.kernel_drops.get_mut(d.endpoint)) {
            *last = n;
        }
        let now = now();
        self.core.expire(now);
        let r = &mut self.scratch;
        self.core
            .receive_into(d.endpoint, d.from, &d.bytes, now, unix_time_us(), r);
        if let Some(t) = &mut self.tlog {
            t.write_records(&r.tlog, r.tlog_records);
        }
        self.pending.extend(r.inbound.drain(..));
        r.clear();
    }

    /// The next message for the state machine. Cancel-safe.
    pub async fn recv(&mut self) -> Inbound {
        loop {
            if let Some(i) = self.pending.pop_front() {
                return i;
            }
            match self.rx.recv().await {
                Some(d) => self.absorb(d),
                // Readers only stop when the Link is dropped, so this cannot happen while
                // `self` lives; wait forever rather than invent a message.
                None => return std::future::pending().await,
            }
        }
    }

    /// The next message, waiting at most `timeout`, and every message already received after
    /// it (empty on timeout). Cancel-safe.
    pub async fn recv_within(&mut self, timeout: Duration) -> Vec<Inbound> {
        let Ok(first) = tokio::time::timeout(timeout, self.recv()).await else {
            return Vec::new();
        };
        let mut out = vec![first];
        out.extend(std::iter::from_fn(|| self.try_recv()));
        out
    }

    /// Frames refused under signing since the last call (kept in the ground-station role).
    pub fn take_refused(&mut self) -> Vec<Refused> {
        self.core.take_refused()
    }

    /// A message already received, without waiting (for loops that poll between steps).
    pub fn try_recv(&mut self) -> Option<Inbound> {
        loop {
            if let Some(i) = self.pending.pop_front() {
                return Some(i);
            }
            let d = self.rx.try_recv().ok()?;
            self.absorb(d);
        }
    }

    /// Peers forgotten since the last call (expired or made room for a newcomer).
    pub fn take_forgotten(&mut self) -> Vec<PeerId> {
        self.core.take_forgotten()
    }

    /// Whether a message to [`Destination::All`] would reach anyone now (silent peers are
    /// forgotten first): a driver need not build what nobody would receive.
    pub fn has_audience(&mut self) -> bool {
        self.core.expire(now());
        self.core.has_audience()
    }

    /// Send `out` as MAVLink 2 (signed when a key is set) to `dest`.
    pub async fn send(&mut self, dest: Destination, out: &Outbound) {
        self.core.expire(now());
        // Taken for the awaits below (a dropped send only loses the buffers' capacity).
        let mut planned = std::mem::take(&mut self.planned);
        self.core
            .plan_send_into(dest, out, unix_time_us(), &mut planned);
        if let (Some(t), Some(rec)) = (&mut self.tlog, planned.tlog()) {
            t.write_records(rec, 1);
        }
        for d in planned.datagrams() {
            let ok = match self.sockets[d.endpoint].send_to(d.bytes, d.addr).await {
                Ok(_) => true,
                Err(e) => {
                    tracing::debug!("link: send to {} failed: {e}", d.addr);
                    false
                }
            };
            self.core.sent(ok);
        }
        self.planned = planned;
    }

    /// Counters so far (the core's, plus the log file's failures).
    pub fn stats(&self) -> LinkStats {
        LinkStats {
            tlog_errors: self.tlog.as_ref().map_or(0, TlogFile::errors),
            tlog_records: self.tlog.as_ref().map_or(0, TlogFile::records),
            dropped_kernel: self.kernel_drops.iter().map(|&n| u64::from(n)).sum(),
            ..self.core.stats()
        }
    }

    /// Whether a `.tlog` was opened (`--log`), working or not.
    pub fn logging(&self) -> bool {
        self.tlog.is_some()
    }

    /// Set or clear the signing key (SETUP_SIGNING; the state machine decides whether to).
    pub fn set_signing(&mut self, key: Option<SigningKey>) {
        self.core.set_signing(key);
    }

    /// Whether a signing key is set.
    pub fn signing(&self) -> bool {
        self.core.signing()
    }

    /// The address of a remembered peer or udpout target.
    pub fn peer_addr(&self, peer: PeerId) -> Option<SocketAddr> {
        self.core.peers().get(peer).map(|p| p.addr)
    }

    /// Write buffered `.tlog` records to disk (call on shutdown).
    pub async fn flush(&mut self) {
        if let Some(t) = &mut self.tlog {
            t.flush();
        }
    }
}
