//! Who the vehicle talks to: the udpin peers it has heard and the fixed udpout targets.
//!
//! Pure bookkeeping: the driver passes `now`. A udpin peer is remembered from its first admitted
//! frame until it has been silent for the peer timeout.
//!
//! Admission (issue 10 item 3): at most [`MAX_PEERS`] udpin peers. Ground stations already
//! served keep their service: when the table is full, a newcomer may only take the place of a
//! peer that has been silent for [`PEER_IDLE`] (the longest-silent, unauthenticated ones
//! first); under signing an authenticated newcomer may also take the place of an
//! unauthenticated peer (which gets nothing anyway), and an unauthenticated one never takes an
//! authenticated peer's. Otherwise the newcomer is refused: its frames are dropped (counted in
//! `LinkStats::refused_peers`) until a place frees up. The old rule evicted the stalest peer
//! for every newcomer, so 40 sockets heartbeating at 1 Hz churned the table and the first
//! GCS's ATTITUDE fell from 20 to 14 Hz. Each destination has its own outgoing
//! sequence counter, so every ground station sees gap-free sequence numbers from us and can
//! measure packet loss from them (a shared counter would show the frames sent to others as loss).

use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// Identifies a peer for as long as it is remembered; a forgotten peer that comes back gets a
/// new id.
pub type PeerId = u64;

/// Peers remembered at most (see the admission rule in the module doc).
pub const MAX_PEERS: usize = 32;
/// Silence after which a peer's place may go to a newcomer: three missed 1 Hz heartbeats.
pub const PEER_IDLE: Duration = Duration::from_secs(3);

/// A destination the link can send to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peer {
    /// Stable id.
    pub id: PeerId,
    /// Index of the endpoint (socket) that reaches it.
    pub endpoint: usize,
    /// Its address.
    pub addr: SocketAddr,
    /// Whether it has sent a correctly signed frame under the current key (udpout targets are
    /// configured by the operator and count as authenticated).
    pub authenticated: bool,
    /// When we last heard it (`None` for udpout targets, which are never forgotten).
    pub last_heard: Option<Instant>,
    next_seq: u8,
}

impl Peer {
    fn take_seq(&mut self) -> u8 {
        let s = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        s
    }
}

/// The udpout targets and the remembered udpin peers.
#[derive(Debug)]
pub struct PeerTable {
    targets: Vec<Peer>,
    peers: Vec<Peer>,
    /// Ids forgotten (expired or made room) since [`PeerTable::take_forgotten`].
    forgotten: Vec<PeerId>,
    next_id: PeerId,
    timeout: Duration,
}

impl PeerTable {
    /// A table with fixed udpout `targets` (endpoint index, address); they get ids 0, 1, ...
    pub fn new(targets: &[(usize, SocketAddr)], timeout: Duration) -> PeerTable {
        let targets: Vec<Peer> = targets
            .iter()
            .enumerate()
            .map(|(i, &(endpoint, addr))| Peer {
                id: i as PeerId,
                endpoint,
                addr,
                authenticated: true,
                last_heard: None,
                next_seq: 0,
            })
            .collect();
        PeerTable {
            next_id: targets.len() as PeerId,
            targets,
            peers: Vec::new(),
            forgotten: Vec::new(),
            timeout,
        }
    }

    /// The udpout target reached through `endpoint`, if that endpoint is a udpout.
    pub fn target_of(&self, endpoint: usize) -> Option<PeerId> {
        self.targets
            .iter()
            .find(|t| t.endpoint == endpoint)
            .map(|t| t.id)
    }

    /// Record an admitted frame from `addr` on udpin `endpoint`; `None` when the table is full
    /// and no place may be taken (the module doc's admission rule). Authentication, once
    /// earned, stays until [`PeerTable::clear_authentication`].
    pub fn heard(
        &mut self,
        endpoint: usize,
        addr: SocketAddr,
        now: Instant,
        authenticated: bool,
    ) -> Option<PeerId> {
        if let Some(p) = self
            .peers
            .iter_mut()
            .find(|p| p.endpoint == endpoint && p.addr == addr)
        {
            p.last_heard = Some(now);
            p.authenticated |= authenticated;
            return Some(p.id);
        }
        if self.peers.len() >= MAX_PEERS {
            let idle = |p: &Peer| {
                p.last_heard
                    .is_none_or(|t| now.saturating_duration_since(t) >= PEER_IDLE)
            };
            let victim = self
                .peers
                .iter()
                .enumerate()
                .filter(|(_, p)| {
                    if p.authenticated {
                        authenticated && idle(p)
                    } else {
                        idle(p) || authenticated
                    }
                })
                .min_by_key(|(_, p)| (p.authenticated, p.last_heard))
                .map(|(i, _)| i)?;
            let gone = self.peers.swap_remove(victim);
            self.note_forgotten(gone.id);
        }
        let id = self.next_id;
        self.next_id += 1;
        self.peers.push(Peer {
            id,
            endpoint,
            addr,
            authenticated,
            last_heard: Some(now),
            next_seq: 0,
        });
        Some(id)
    }

    /// Forget udpin peers silent for longer than the timeout; returns how many were forgotten.
    pub fn expire(&mut self, now: Instant) -> usize {
        let timeout = self.timeout;
        let alive = |p: &Peer| {
            p.last_heard
                .is_some_and(|t| now.saturating_duration_since(t) <= timeout)
        };
        // Called on every send: nothing is allocated unless someone goes.
        if self.peers.iter().all(alive) {
            return 0;
        }
        let mut gone = Vec::new();
        self.peers.retain(|p| {
            let keep = alive(p);
            if !keep {
                gone.push(p.id);
            }
            keep
        });
        for &id in &gone {
            self.note_forgotten(id);
        }
        gone.len()
    }

    fn note_forgotten(&mut self, id: PeerId) {
        // Bounded even if nobody collects them (the ids only matter to per-peer state).
        if self.forgotten.len() >= 4 * MAX_PEERS {
            self.forgotten.remove(0);
        }
        self.forgotten.push(id);
    }

    /// The peers forgotten since the last call (expired, or made room for a newcomer), so
    /// per-peer state elsewhere (message intervals) can be dropped with them.
    pub fn take_forgotten(&mut self) -> Vec<PeerId> {
        std::mem::take(&mut self.forgotten)
    }

    /// A new key was set: every udpin peer must prove it again.
    pub fn clear_authentication(&mut self) {
        for p in &mut self.peers {
            p.authenticated = false;
        }
    }

    /// A destination by id.
    pub fn get(&self, id: PeerId) -> Option<&Peer> {
        self.targets.iter().chain(&self.peers).find(|p| p.id == id)
    }

    /// Every destination, udpout targets first.
    pub fn all(&self) -> impl Iterator<Item = &Peer> {
        self.targets.iter().chain(&self.peers)
    }

    /// Destinations allowed to receive: everything without signing, and under signing the
    /// authenticated ones only (an unauthenticated peer must not be able to pull telemetry).
    pub fn allowed(&self, signing: bool) -> impl Iterator<Item = &Peer> {
        self.all().filter(move |p| !signing || p.authenticated)
    }

    /// Take the next outgoing sequence number for a destination.
    pub fn next_seq(&mut self, id: PeerId) -> Option<u8> {
        self.targets
            .iter_mut()
            .chain(&mut self.peers)
            .find(|p| p.id == id)
            .map(Peer::take_seq)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(port: u16) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], port))
    }

    fn seen(t: &mut PeerTable, e: usize, a: SocketAddr, now: Instant, auth: bool) -> PeerId {
        t.heard(e, a, now, auth).expect("admitted")
    }

    #[test]
    fn ids_are_stable_while_remembered_and_new_after_expiry() {
        let t0 = Instant::now();
        let mut t = PeerTable::new(&[(1, addr(14550))], Duration::from_secs(10));
        assert_eq!(t.target_of(1), Some(0));
        assert_eq!(t.target_of(0), None);
        let a = seen(&mut t, 0, addr(5000), t0, false);
        let b = seen(&mut t, 0, addr(5001), t0, false);
        assert_ne!(a, b);
        assert_eq!(
            seen(&mut t, 0, addr(5000), t0 + Duration::from_secs(9), false),
            a
        );
        // b silent for 11 s, a for 2 s.
        assert_eq!(t.expire(t0 + Duration::from_secs(11)), 1);
        assert!(t.get(b).is_none());
        assert!(t.get(a).is_some());
        assert!(t.get(0).is_some(), "udpout targets are never forgotten");
        let b2 = seen(&mut t, 0, addr(5001), t0 + Duration::from_secs(12), false);
        assert_ne!(b2, b);
    }

    #[test]
    fn same_address_on_another_endpoint_is_another_peer() {
        let t0 = Instant::now();
        let mut t = PeerTable::new(&[], Duration::from_secs(10));
        assert_ne!(
            seen(&mut t, 0, addr(1), t0, false),
            seen(&mut t, 1, addr(1), t0, false)
        );
    }

    #[test]
    fn signing_limits_recipients_to_authenticated_peers() {
        let t0 = Instant::now();
        let mut t = PeerTable::new(&[(2, addr(14550))], Duration::from_secs(10));
        let a = seen(&mut t, 0, addr(1), t0, false);
        let b = seen(&mut t, 0, addr(2), t0, true);
        let ids = |t: &PeerTable, s| t.allowed(s).map(|p| p.id).collect::<Vec<_>>();
        assert_eq!(ids(&t, false), vec![0, a, b]);
        assert_eq!(ids(&t, true), vec![0, b]);
        // Authentication sticks across unsigned heartbeats...
        seen(&mut t, 0, addr(2), t0, false);
        assert_eq!(ids(&t, true), vec![0, b]);
        // ...until the key changes.
        t.clear_authentication();
        assert_eq!(ids(&t, true), vec![0]);
    }

    #[test]
    fn sequence_numbers_are_per_destination_and_wrap() {
        let t0 = Instant::now();
        let mut t = PeerTable::new(&[], Duration::from_secs(10));
        let a = seen(&mut t, 0, addr(1), t0, false);
        let b = seen(&mut t, 0, addr(2), t0, false);
        assert_eq!(t.next_seq(a), Some(0));
        assert_eq!(t.next_seq(a), Some(1));
        assert_eq!(t.next_seq(b), Some(0));
        for _ in 0..254 {
            t.next_seq(a);
        }
        assert_eq!(t.next_seq(a), Some(0));
        assert_eq!(t.next_seq(999), None);
    }

    #[test]
    fn forty_heartbeating_peers_leave_the_first_thirty_two_their_service() {
        let t0 = Instant::now();
        let mut t = PeerTable::new(&[], Duration::from_secs(10));
        let first = seen(&mut t, 0, addr(1000), t0, false);
        // 40 sockets heartbeating once a second for 10 s.
        let mut refused = 0;
        for s in 0..10u64 {
            for i in 0..40u16 {
                let now = t0 + Duration::from_millis(s * 1000 + u64::from(i) * 20);
                if t.heard(0, addr(1000 + i), now, false).is_none() {
                    refused += 1;
                }
            }
        }
        assert_eq!(t.all().count(), MAX_PEERS);
        assert_eq!(
            refused,
            8 * 10,
            "the 8 late sockets are refused, every time"
        );
        assert!(t.get(first).is_some(), "the first GCS was never evicted");
        // One of the served peers goes silent: after PEER_IDLE its place is free.
        let later = t0 + Duration::from_secs(10) + PEER_IDLE;
        for i in 1..32u16 {
            seen(&mut t, 0, addr(1000 + i), later, false);
        }
        assert!(t.heard(0, addr(1035), later, false).is_some());
        assert!(t.get(first).is_none(), "the idle one made room");
    }

    #[test]
    fn under_signing_an_unauthenticated_newcomer_never_takes_a_signed_peers_place() {
        let t0 = Instant::now();
        let mut t = PeerTable::new(&[], Duration::from_secs(100));
        let signed = seen(&mut t, 0, addr(1), t0, true);
        let unsigned = seen(&mut t, 0, addr(2), t0, false);
        for i in 0..(MAX_PEERS as u16 - 2) {
            seen(&mut t, 0, addr(100 + i), t0, true);
        }
        // Everyone idle for a long time; an unauthenticated newcomer takes the unsigned one.
        let late = t0 + Duration::from_secs(50);
        assert!(t.heard(0, addr(9998), late, false).is_some());
        assert!(t.get(unsigned).is_none());
        assert!(t.get(signed).is_some());
        // Table full of signed peers and the newcomer unsigned: refused, however idle they are.
        let n = seen(&mut t, 0, addr(9998), late, true);
        assert_eq!(t.heard(0, addr(9997), late, false), None);
        // An authenticated newcomer takes an idle signed peer's place (the stalest).
        assert!(t.heard(0, addr(9996), late, true).is_some());
        assert!(t.get(signed).is_none());
        assert!(t.get(n).is_some());
    }
}
