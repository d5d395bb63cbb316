//! `udpin:IP:PORT` / `udpout:IP:PORT` link addresses, the forms MAVProxy and pymavlink use.
//!
//! Shared by the vehicle and the ground station so both accept exactly the same `--link`
//! syntax. Parsing only: which sockets an address leads to is each driver's business.

use std::net::SocketAddr;
use std::str::FromStr;

/// The port ground stations listen on by convention (QGroundControl, MAVProxy): the vehicle
/// pushes there by default and heli-gcs listens there by default.
pub const GCS_PORT: u16 = 14550;
/// The port the vehicle serves on by default (`udpin:0.0.0.0:14560`).
pub const VEHICLE_PORT: u16 = 14560;

/// One UDP endpoint: where to listen, or where to push to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    /// Bind here and serve every peer that talks to us (port 0 = any free port).
    UdpIn(SocketAddr),
    /// Push to a peer at this address (from an ephemeral local port).
    UdpOut(SocketAddr),
}

/// Why a link address was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EndpointError {
    /// No `kind:` prefix.
    #[error("link {input:?} has no kind; expected udpin:IP:PORT or udpout:IP:PORT")]
    MissingKind {
        /// What was given.
        input: String,
    },
    /// A prefix other than udpin/udpout.
    #[error("link {input:?} has kind {kind:?}; accepted kinds are udpin and udpout")]
    UnknownKind {
        /// What was given.
        input: String,
        /// The prefix found.
        kind: String,
    },
    /// The address part is not IP:PORT.
    #[error(
        "link {input:?}: {address:?} is not IP:PORT (numeric IPv4 like 127.0.0.1:14550, or [IPv6]:PORT)"
    )]
    BadAddress {
        /// What was given.
        input: String,
        /// The address part.
        address: String,
    },
    /// A udpout target that cannot receive: port 0 or an unspecified IP.
    #[error("link {input:?}: udpout needs a concrete IP and a non-zero port to send to")]
    BadTarget {
        /// What was given.
        input: String,
    },
}

impl FromStr for Endpoint {
    type Err = EndpointError;

    fn from_str(input: &str) -> Result<Endpoint, EndpointError> {
        let s = input.trim();
        let (kind, address) = s
            .split_once(':')
            .ok_or_else(|| EndpointError::MissingKind {
                input: input.to_owned(),
            })?;
        let kind_lower = kind.to_ascii_lowercase();
        if kind_lower != "udpin" && kind_lower != "udpout" {
            return Err(EndpointError::UnknownKind {
                input: input.to_owned(),
                kind: kind.to_owned(),
            });
        }
        let addr: SocketAddr = address.parse().map_err(|_| EndpointError::BadAddress {
            input: input.to_owned(),
            address: address.to_owned(),
        })?;
        match kind_lower.as_str() {
            "udpin" => Ok(Endpoint::UdpIn(addr)),
            "udpout" => {
                if addr.port() == 0 || addr.ip().is_unspecified() {
                    return Err(EndpointError::BadTarget {
                        input: input.to_owned(),
                    });
                }
                Ok(Endpoint::UdpOut(addr))
            }
            _ => Err(EndpointError::UnknownKind {
                input: input.to_owned(),
                kind: kind.to_owned(),
            }),
        }
    }
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::UdpIn(a) => write!(f, "udpin:{a}"),
            Endpoint::UdpOut(a) => write!(f, "udpout:{a}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_both_kinds_and_round_trips() {
        for s in [
            "udpin:0.0.0.0:14560",
            "udpout:127.0.0.1:14550",
            "udpin:[::1]:0",
        ] {
            let e: Endpoint = s.parse().expect("valid");
            assert_eq!(e.to_string(), s);
        }
        assert_eq!(
            "UDPIN:127.0.0.1:5".parse::<Endpoint>(),
            Ok(Endpoint::UdpIn(SocketAddr::from(([127, 0, 0, 1], 5))))
        );
    }

    #[test]
    fn refusals_name_the_input_and_what_is_accepted() {
        let e = "tcp:127.0.0.1:5760".parse::<Endpoint>().expect_err("tcp");
        assert!(matches!(e, EndpointError::UnknownKind { .. }));
        assert!(e.to_string().contains("udpin and udpout"));
        assert!(matches!(
            "127.0.0.1".parse::<Endpoint>(),
            Err(EndpointError::MissingKind { .. })
        ));
        assert!(matches!(
            "127.0.0.1:14550".parse::<Endpoint>(),
            Err(EndpointError::UnknownKind { .. })
        ));
        assert!(matches!(
            "udpin".parse::<Endpoint>(),
            Err(EndpointError::MissingKind { .. })
        ));
        let e = "udpout:localhost:14550"
            .parse::<Endpoint>()
            .expect_err("hostname");
        assert!(e.to_string().contains("localhost:14550"));
        assert!(matches!(
            "udpout:127.0.0.1:0".parse::<Endpoint>(),
            Err(EndpointError::BadTarget { .. })
        ));
        assert!(matches!(
            "udpout:0.0.0.0:14550".parse::<Endpoint>(),
            Err(EndpointError::BadTarget { .. })
        ));
        assert!(matches!(
            "udpin:1.2.3.4:99999".parse::<Endpoint>(),
            Err(EndpointError::BadAddress { .. })
        ));
    }
}
