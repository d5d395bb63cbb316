//! The vehicle's link addresses: the shared `udpin:IP:PORT` / `udpout:IP:PORT` syntax of
//! `heli_protocol::endpoint`, and the vehicle's defaults.

pub use heli_protocol::endpoint::{Endpoint, EndpointError, GCS_PORT, VEHICLE_PORT};
use std::net::SocketAddr;

/// The vehicle's default links: serve on 0.0.0.0:14560 and push to a ground station on
/// 127.0.0.1:14550, so a ground station on the same host connects by itself.
pub fn default_endpoints() -> Vec<Endpoint> {
    vec![
        Endpoint::UdpIn(SocketAddr::from(([0, 0, 0, 0], VEHICLE_PORT))),
        Endpoint::UdpOut(SocketAddr::from(([127, 0, 0, 1], GCS_PORT))),
    ]
}
