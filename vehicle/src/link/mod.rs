//! The vehicle's UDP link: `heli_protocol::link` (the one link driver of the vehicle and the
//! ground station, in the vehicle role), re-exported under the vehicle's names, plus the
//! vehicle's default endpoints ([`endpoint`]).

pub(crate) mod endpoint;

pub use endpoint::{Endpoint, EndpointError, default_endpoints};
pub use heli_protocol::link::{
    DEFAULT_PEER_TIMEOUT, Destination, Inbound, InboundMessage, Link, LinkConfig, LinkStats,
    PeerId, Role, core, peers, unix_time_us,
};
