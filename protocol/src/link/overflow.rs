//! Counting the datagrams the kernel drops: when a socket's receive buffer is full, Linux drops
//! what arrives and counts it per socket; with SO_RXQ_OVFL set, every datagram received carries
//! that counter (datagrams dropped on this socket since it was opened) as a control message.
//! Without it a flood beyond what the link can take (about 5000 PARAM_SET/s, docs/reliability.md)
//! loses frames silently. Elsewhere than Linux the counter is unavailable and nothing is counted.

use std::io;
use std::net::SocketAddr;

use tokio::net::UdpSocket;

#[cfg(target_os = "linux")]
mod imp {
    use std::io::{self, IoSliceMut};
    use std::net::{SocketAddr, SocketAddrV4, SocketAddrV6};
    use std::os::fd::AsRawFd;

    use nix::sys::socket::{
        ControlMessageOwned, MsgFlags, SockaddrLike, SockaddrStorage, recvmsg, setsockopt, sockopt,
    };
    use tokio::net::UdpSocket;

    pub(super) fn enable(socket: &UdpSocket) -> io::Result<()> {
        setsockopt(socket, sockopt::RxqOvfl, &1).map_err(io::Error::from)
    }

    pub(super) fn control_buffer() -> Vec<u8> {
        nix::cmsg_space!(u32)
    }

    pub(super) fn recv_from(
        socket: &UdpSocket,
        buf: &mut [u8],
        control: &mut [u8],
    ) -> io::Result<(usize, SocketAddr, Option<u32>)> {
        let mut iov = [IoSliceMut::new(buf)];
        let msg = recvmsg::<SockaddrStorage>(
            socket.as_raw_fd(),
            &mut iov,
            Some(control),
            MsgFlags::MSG_DONTWAIT,
        )
        .map_err(io::Error::from)?;
        let drops = msg.cmsgs().ok().and_then(|mut c| {
            c.find_map(|m| match m {
                ControlMessageOwned::RxqOvfl(n) => Some(n),
                _ => None,
            })
        });
        let from = msg
            .address
            .as_ref()
            .and_then(|a| {
                a.as_sockaddr_in()
                    .map(|v4| SocketAddr::V4(SocketAddrV4::from(*v4)))
                    .or_else(|| {
                        a.as_sockaddr_in6()
                            .map(|v6| SocketAddr::V6(SocketAddrV6::from(*v6)))
                    })
            })
            .ok_or_else(|| {
                io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!(
                        "datagram from an address that is not IP (family {:?})",
                        msg.address.as_ref().and_then(SockaddrLike::family)
                    ),
                )
            })?;
        Ok((msg.bytes, from, drops))
    }
}

#[cfg(not(target_os = "linux"))]
mod imp {
    use std::io;
    use std::net::SocketAddr;

    use tokio::net::UdpSocket;

    pub(super) fn enable(_: &UdpSocket) -> io::Result<()> {
        Err(io::Error::new(
            io::ErrorKind::Unsupported,
            "SO_RXQ_OVFL is Linux only",
        ))
    }

    pub(super) fn control_buffer() -> Vec<u8> {
        Vec::new()
    }

    pub(super) fn recv_from(
        socket: &UdpSocket,
        buf: &mut [u8],
        _: &mut [u8],
    ) -> io::Result<(usize, SocketAddr, Option<u32>)> {
        let (n, from) = socket.try_recv_from(buf)?;
        Ok((n, from, None))
    }
}

/// Ask the kernel to tell, with every datagram, how many it dropped on `socket`.
pub(crate) fn enable(socket: &UdpSocket) -> io::Result<()> {
    imp::enable(socket)
}

/// A control-message buffer for [`recv_from`].
pub(crate) fn control_buffer() -> Vec<u8> {
    imp::control_buffer()
}

/// Receive one datagram without blocking (`WouldBlock` when there is none, for tokio's
/// `async_io`): its length, its sender and the socket's drop counter if the kernel sent it.
pub(crate) fn recv_from(
    socket: &UdpSocket,
    buf: &mut [u8],
    control: &mut [u8],
) -> io::Result<(usize, SocketAddr, Option<u32>)> {
    imp::recv_from(socket, buf, control)
}
