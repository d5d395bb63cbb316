//! MAVLink 2 message signing: the secret key, signatures, replay protection and the rule for
//! which frames a signing vehicle accepts.
//!
//! The `mavlink` crate's `SigningData` reads the system clock inside and offers no hook for the
//! unsigned allow-list, so only its SHA-256 signature routine is used here; the stream and
//! timestamp bookkeeping is ours and takes the current time as an argument. Rules from the
//! MAVLink signing guide:
//! - the signature is the first 6 bytes of SHA-256(key ‖ frame from STX through timestamp);
//! - each (link id, system id, component id) is a stream whose timestamps must strictly rise;
//! - a new stream more than one minute behind the local timestamp is refused;
//! - the local timestamp is max(own clock, highest timestamp of any correctly signed frame).
//!
//! One deliberate addition (issue 10 item 10): a frame stamped more than [`FUTURE_WINDOW`]
//! ahead of our own clock is refused. The spec's rules alone let one correctly signed frame
//! stamped a day ahead (a key holder with a wrong clock, or such a frame replayed later) raise
//! the local timestamp by a day, after which every new stream (a second GCS, a new link id,
//! any stream after a key change) is "more than a minute behind" and refused until restart,
//! and the stream it arrived on refuses its real owner for that day. Bounding what may be
//! accepted keeps the local timestamp within a minute of our clock, so honest streams (whose
//! clocks agree with ours within the minute the spec already assumes) always get in. A key
//! change forgets the streams and the highest timestamp: they belong to the old key.

use std::collections::HashMap;
use std::path::Path;

use mavlink::MessageData;

use crate::dialect::{HEARTBEAT_DATA, RADIO_STATUS_DATA};
use crate::frame::{Frame, SIGNATURE_LEN};

/// Signing timestamps count 10 µs units from 2015-01-01 00:00:00 UTC.
pub const SIGNING_EPOCH_UNIX_S: u64 = 1_420_070_400;
/// One minute in signing-timestamp units: how far behind a new stream may start.
pub const NEW_STREAM_WINDOW: u64 = 60 * 100_000;
/// How far ahead of our own clock a signed frame may be stamped (one minute, in signing
/// timestamp units): further ahead is refused, so no frame can push the local timestamp out
/// of reach of honest streams.
pub const FUTURE_WINDOW: u64 = 60 * 100_000;
/// Streams remembered at most; the stalest is forgotten first. Only key holders can create
/// streams, so this bounds memory against a misbehaving peer rather than an attacker.
pub const MAX_STREAMS: usize = 256;
/// HEARTBEAT and RADIO_STATUS are accepted unsigned: they cannot command anything, and radios
/// inject RADIO_STATUS without knowing the key.
pub const UNSIGNED_ALLOWED: [u32; 2] = [HEARTBEAT_DATA::ID, RADIO_STATUS_DATA::ID];
/// What a ground station accepts unsigned under signing: RADIO_STATUS only (an unsigned
/// HEARTBEAT would show a vehicle, its mode and its arming state that are not real).
pub const GCS_UNSIGNED_ALLOWED: [u32; 1] = [RADIO_STATUS_DATA::ID];

/// The signing timestamp (10 µs units since 2015-01-01) of a Unix time in microseconds.
pub fn signing_timestamp(unix_time_us: u64) -> u64 {
    unix_time_us.saturating_sub(SIGNING_EPOCH_UNIX_S * 1_000_000) / 10
}

/// A 32-byte MAVLink 2 signing secret. `Debug` never shows it.
#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey([u8; 32]);

impl std::fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SigningKey(<redacted>)")
    }
}

/// Why a signing key could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SigningKeyError {
    /// The key file could not be read.
    #[error("cannot read signing key file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not 64 characters long (after trimming whitespace).
    #[error("signing key has {len} characters; expected exactly 64 hex digits (32 bytes)")]
    BadLength {
        /// Characters found.
        len: usize,
    },
    /// The text has a character that is not a hex digit. The character is not echoed: it is
    /// part of a secret.
    #[error(
        "signing key has a non-hex character at position {position}; expected 64 hex digits (0-9, a-f, A-F)"
    )]
    BadCharacter {
        /// Position of the first bad character.
        position: usize,
    },
}

impl SigningKey {
    /// A key from its 32 bytes (an all-zero key is what SETUP_SIGNING uses to mean "off";
    /// deciding that is the caller's business).
    pub fn from_bytes(bytes: [u8; 32]) -> SigningKey {
        SigningKey(bytes)
    }

    /// The key's bytes, for SETUP_SIGNING handling and signing.
    pub fn as_bytes(&self) -> &[u8; 32] {
        &self.0
    }

    /// Whether every byte is zero (SETUP_SIGNING's "disable signing").
    pub fn is_zero(&self) -> bool {
        self.0.iter().all(|&b| b == 0)
    }

    /// A key from 64 hex characters, surrounding whitespace ignored (the format of
    /// `--signing-key FILE`, and what pymavlink's `bytes.fromhex(...)` takes).
    pub fn from_hex(text: &str) -> Result<SigningKey, SigningKeyError> {
        let text = text.trim();
        if let Some(position) = text.chars().position(|c| !c.is_ascii_hexdigit()) {
            return Err(SigningKeyError::BadCharacter { position });
        }
        if text.len() != 64 {
            return Err(SigningKeyError::BadLength { len: text.len() });
        }
        let mut key = [0u8; 32];
        for (i, byte) in key.iter_mut().enumerate() {
            let pair = &text[2 * i..2 * i + 2];
            *byte = u8::from_str_radix(pair, 16)
                .map_err(|_| SigningKeyError::BadCharacter { position: 2 * i })?;
        }
        Ok(SigningKey(key))
    }

    /// Read a key file of 64 hex characters.
    pub fn from_file(path: &Path) -> Result<SigningKey, SigningKeyError> {
        let text = std::fs::read_to_string(path).map_err(|source| SigningKeyError::Io {
            path: path.display().to_string(),
            source,
        })?;
        SigningKey::from_hex(&text)
    }

    /// The 6-byte signature of a signed MAVLink 2 frame whose link id and timestamp are already
    /// in place (the last 6 bytes, the signature itself, are not read): the first 6 bytes of
    /// SHA-256(key ‖ the frame up to its signature), as the mavlink crate computes it, hashed
    /// straight from `frame` (no copy into a frame buffer first).
    pub fn signature_of(&self, frame: &[u8]) -> Option<[u8; 6]> {
        use sha2::{Digest, Sha256};
        if frame.len() < SIGNATURE_LEN || frame.len() > MAX_SIGNED_FRAME {
            return None;
        }
        let mut hasher = Sha256::new();
        hasher.update(self.0);
        hasher.update(&frame[..frame.len() - 6]);
        let digest = hasher.finalize();
        let mut value = [0u8; 6];
        value.copy_from_slice(&digest[..6]);
        Some(value)
    }
}

/// The longest signed MAVLink 2 frame: header, 255 payload bytes, CRC, signature.
const MAX_SIGNED_FRAME: usize =
    crate::frame::V2_HEADER_LEN + 255 + crate::frame::CRC_LEN + SIGNATURE_LEN;

/// Why a signed frame was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SignatureError {
    /// The frame carries no signature (MAVLink 1, or MAVLink 2 without the flag).
    #[error("frame is not signed")]
    Unsigned,
    /// The signature does not match the key.
    #[error("signature does not match the key")]
    BadSignature,
    /// The timestamp is not above the stream's last one.
    #[error("replayed or reordered frame: timestamp {timestamp} ≤ stream's last {last}")]
    Replay {
        /// The frame's timestamp.
        timestamp: u64,
        /// The stream's last accepted timestamp.
        last: u64,
    },
    /// A new stream that starts more than a minute behind the local timestamp.
    #[error("new stream starts at {timestamp}, more than a minute behind local time {local}")]
    StaleStream {
        /// The frame's timestamp.
        timestamp: u64,
        /// The local timestamp.
        local: u64,
    },
    /// A frame stamped more than [`FUTURE_WINDOW`] ahead of our own clock.
    #[error("timestamp {timestamp} is more than a minute ahead of our clock {now}")]
    FromTheFuture {
        /// The frame's timestamp.
        timestamp: u64,
        /// Our clock as a signing timestamp.
        now: u64,
    },
}

/// Signature checking state for one receiving link.
#[derive(Debug, Default)]
pub struct Verifier {
    streams: HashMap<(u8, u8, u8), u64>,
    highest: u64,
}

impl Verifier {
    /// A verifier that has seen nothing.
    pub fn new() -> Verifier {
        Verifier::default()
    }

    /// Forget every stream and the highest timestamp seen (after a key change: they belong to
    /// the old key).
    pub fn reset(&mut self) {
        self.streams.clear();
        self.highest = 0;
    }

    /// The highest timestamp accepted so far (0 after a reset).
    pub fn highest(&self) -> u64 {
        self.highest
    }

    /// Check `frame` against `key`; `now` is the local clock as a signing timestamp.
    /// Only a correctly signed, fresh frame updates the stream state, so a forged frame cannot
    /// poison it (pymavlink 2.4.50 gets this wrong).
    pub fn verify(
        &mut self,
        key: &SigningKey,
        frame: &Frame,
        now: u64,
    ) -> Result<(), SignatureError> {
        let sig = frame.signature().ok_or(SignatureError::Unsigned)?;
        // Header ids are ≤ 255 for frames our parser accepts (no 32-bit system id flag).
        let stream = (
            sig.link_id,
            frame.header.system_id as u8,
            frame.header.component_id,
        );
        if sig.timestamp > now.saturating_add(FUTURE_WINDOW) {
            return Err(SignatureError::FromTheFuture {
                timestamp: sig.timestamp,
                now,
            });
        }
        let local = self.highest.max(now);
        match self.streams.get(&stream) {
            Some(&last) if sig.timestamp <= last => {
                return Err(SignatureError::Replay {
                    timestamp: sig.timestamp,
                    last,
                });
            }
            None if sig.timestamp + NEW_STREAM_WINDOW < local => {
                return Err(SignatureError::StaleStream {
                    timestamp: sig.timestamp,
                    local,
                });
            }
            _ => {}
        }
        if key.signature_of(&frame.raw) != Some(sig.value) {
            return Err(SignatureError::BadSignature);
        }
        if !self.streams.contains_key(&stream) && self.streams.len() >= MAX_STREAMS {
            let stalest = self
                .streams
                .iter()
                .min_by_key(|(_, ts)| **ts)
                .map(|(k, _)| *k);
            if let Some(k) = stalest {
                self.streams.remove(&k);
            }
        }
        self.streams.insert(stream, sig.timestamp);
        self.highest = self.highest.max(sig.timestamp);
        Ok(())
    }
}

/// What to do with a received frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admission {
    /// Accept it. `authenticated` is true only when a key is set and the signature verified.
    Accept {
        /// Whether the frame proved knowledge of the key.
        authenticated: bool,
    },
    /// Drop it.
    Drop(DropReason),
}

/// Why a frame was dropped under signing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    /// Unsigned (or MAVLink 1) and not on the allow-list.
    Unsigned,
    /// Signed, but the signature or its timestamp is wrong.
    BadSignature(SignatureError),
}

/// The signing rule: without a key accept everything (unauthenticated); with a key accept
/// correctly signed fresh frames, and otherwise only HEARTBEAT and RADIO_STATUS.
pub fn admit(
    key: Option<&SigningKey>,
    verifier: &mut Verifier,
    frame: &Frame,
    now: u64,
) -> Admission {
    admit_allowing(key, verifier, frame, now, &UNSIGNED_ALLOWED)
}

/// [`admit`] with another allow-list of unsigned message ids (a ground station takes only
/// RADIO_STATUS: [`GCS_UNSIGNED_ALLOWED`]).
pub fn admit_allowing(
    key: Option<&SigningKey>,
    verifier: &mut Verifier,
    frame: &Frame,
    now: u64,
    unsigned_allowed: &[u32],
) -> Admission {
    let Some(key) = key else {
        return Admission::Accept {
            authenticated: false,
        };
    };
    let result = if frame.signed {
        verifier.verify(key, frame, now)
    } else {
        Err(SignatureError::Unsigned)
    };
    match result {
        Ok(()) => Admission::Accept {
            authenticated: true,
        },
        Err(_) if unsigned_allowed.contains(&frame.msg_id) => Admission::Accept {
            authenticated: false,
        },
        Err(SignatureError::Unsigned) => Admission::Drop(DropReason::Unsigned),
        Err(e) => Admission::Drop(DropReason::BadSignature(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEX: &str = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

    #[test]
    fn hex_key_parses_with_whitespace_and_either_case() {
        let k = SigningKey::from_hex(&format!("  {}\n", HEX.to_uppercase())).expect("valid");
        assert_eq!(k.as_bytes()[31], 0x1f);
        assert!(!k.is_zero());
        assert!(SigningKey::from_bytes([0; 32]).is_zero());
    }

    #[test]
    fn bad_keys_are_refused_without_echoing_them() {
        let e = SigningKey::from_hex(&HEX[..62]).expect_err("short");
        assert!(matches!(e, SigningKeyError::BadLength { len: 62 }));
        assert!(e.to_string().contains("64 hex"));
        let secretish = format!("{}zz", &HEX[..62]);
        let e = SigningKey::from_hex(&secretish).expect_err("bad char");
        assert!(matches!(e, SigningKeyError::BadCharacter { position: 62 }));
        assert!(!e.to_string().contains("zz"));
        assert!(!e.to_string().contains(&HEX[..10]));
        // Multi-byte characters are refused as characters, not split.
        assert!(matches!(
            SigningKey::from_hex(&format!("é{}", &HEX[..63])),
            Err(SigningKeyError::BadCharacter { position: 0 })
        ));
        let e = SigningKey::from_file(Path::new("/nonexistent/heli.key")).expect_err("missing");
        assert!(e.to_string().contains("/nonexistent/heli.key"));
    }

    #[test]
    fn debug_never_shows_the_key() {
        let k = SigningKey::from_hex(HEX).expect("valid");
        let shown = format!("{k:?} {:?}", Some(k.clone()));
        assert!(!shown.contains("0102") && !shown.contains('1'), "{shown}");
        assert!(shown.contains("redacted"));
    }

    #[test]
    fn signing_epoch() {
        assert_eq!(signing_timestamp(SIGNING_EPOCH_UNIX_S * 1_000_000), 0);
        assert_eq!(signing_timestamp(SIGNING_EPOCH_UNIX_S * 1_000_000 + 25), 2);
        assert_eq!(signing_timestamp(0), 0);
    }

    fn signed(key: &SigningKey, sys: u8, link: u8, timestamp: u64) -> Frame {
        use crate::encode::{SignWith, encode_v2_frame};
        use crate::frame::parse_datagram;
        let bytes = encode_v2_frame(
            sys,
            190,
            0,
            0,
            &[0; 9],
            50,
            Some(SignWith {
                key,
                link_id: link,
                timestamp,
            }),
        );
        let mut frames = parse_datagram(&bytes);
        match frames.pop() {
            Some(Ok(f)) => f,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_frame_stamped_a_day_ahead_does_not_lock_out_new_streams() {
        let key = SigningKey::from_bytes([3; 32]);
        let now = 1_000_000_000_000u64;
        let day = 24 * 3600 * 100_000;
        let mut v = Verifier::new();
        assert_eq!(v.verify(&key, &signed(&key, 255, 0, now), now), Ok(()));
        // One correctly signed frame a day ahead, on a stream of its own.
        assert!(matches!(
            v.verify(&key, &signed(&key, 250, 0, now + day), now + 10),
            Err(SignatureError::FromTheFuture { .. })
        ));
        assert!(v.highest() < now + FUTURE_WINDOW);
        // A second GCS, a new link id, and the first GCS's own stream all still get in.
        assert_eq!(
            v.verify(&key, &signed(&key, 251, 0, now + 20), now + 20),
            Ok(())
        );
        assert_eq!(
            v.verify(&key, &signed(&key, 255, 3, now + 30), now + 30),
            Ok(())
        );
        assert_eq!(
            v.verify(&key, &signed(&key, 255, 0, now + 40), now + 40),
            Ok(())
        );
        // Within the window ahead is accepted (clocks a little apart), and the spec's rules
        // still hold: a new stream more than a minute behind that is refused...
        let ahead = now + FUTURE_WINDOW - 100;
        assert_eq!(
            v.verify(&key, &signed(&key, 252, 0, ahead), now + 50),
            Ok(())
        );
        assert!(matches!(
            v.verify(
                &key,
                &signed(&key, 253, 0, now - NEW_STREAM_WINDOW),
                now + 60
            ),
            Err(SignatureError::StaleStream { .. })
        ));
        // ...but a stream at our own clock is within a minute of it and gets in.
        assert_eq!(
            v.verify(&key, &signed(&key, 254, 0, now + 70), now + 70),
            Ok(())
        );
        // A key change forgets the streams and the highest timestamp.
        v.reset();
        assert_eq!(v.highest(), 0);
        let key2 = SigningKey::from_bytes([4; 32]);
        assert_eq!(
            v.verify(&key2, &signed(&key2, 255, 0, now + 80), now + 80),
            Ok(())
        );
    }

    #[test]
    fn stream_table_is_bounded() {
        use crate::encode::{SignWith, encode_v2_frame};
        use crate::frame::parse_datagram;
        let key = SigningKey::from_bytes([2; 32]);
        let mut v = Verifier::new();
        for sys in 0..=255u8 {
            for link in 0..2u8 {
                let bytes = encode_v2_frame(
                    sys,
                    1,
                    0,
                    0,
                    &[0; 9],
                    50,
                    Some(SignWith {
                        key: &key,
                        link_id: link,
                        timestamp: 1000,
                    }),
                );
                let frames = parse_datagram(&bytes);
                let [Ok(f)] = &frames[..] else {
                    panic!("{frames:?}")
                };
                assert_eq!(v.verify(&key, f, 1000), Ok(()));
            }
        }
        assert!(v.streams.len() <= MAX_STREAMS);
    }
}
