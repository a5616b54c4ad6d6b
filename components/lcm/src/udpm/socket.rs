//! The few socket calls std and socket2 lack: `recvmsg` with the kernel's receive timestamp
//! and drop counter, `SO_RCVBUFFORCE`, `IP_MULTICAST_ALL`.

use crate::LcmError;
use socket2::Socket;
use std::io;
use std::net::{Ipv4Addr, SocketAddrV4};
use std::os::fd::AsRawFd;

/// One received datagram.
#[derive(Debug)]
pub(crate) struct Received {
    pub len: usize,
    pub from: SocketAddrV4,
    /// Kernel receive time (`SO_TIMESTAMP`), else the time of the call; µs since the epoch.
    pub recv_utime: i64,
    /// Running total of datagrams the kernel dropped on this socket (`SO_RXQ_OVFL`).
    pub kernel_drops: Option<u32>,
}

fn setsockopt_int(
    s: &Socket,
    level: libc::c_int,
    name: libc::c_int,
    v: libc::c_int,
) -> io::Result<()> {
    // SAFETY: valid fd, pointer to a live c_int and its size.
    let r = unsafe {
        libc::setsockopt(
            s.as_raw_fd(),
            level,
            name,
            (&v as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Options on the receive socket before it binds.
pub(crate) fn prepare_receive(s: &Socket) -> Result<(), LcmError> {
    // Receive only the groups this socket joins, not every group some socket on the host joined.
    #[cfg(target_os = "linux")]
    setsockopt_int(s, libc::IPPROTO_IP, libc::IP_MULTICAST_ALL, 0)
        .map_err(|e| LcmError::io("setting IP_MULTICAST_ALL", e))?;
    #[cfg(target_os = "linux")]
    if let Err(e) = setsockopt_int(s, libc::SOL_SOCKET, libc::SO_RXQ_OVFL, 1) {
        tracing::debug!("SO_RXQ_OVFL unavailable, kernel drops will not be counted: {e}");
    }
    if let Err(e) = setsockopt_int(s, libc::SOL_SOCKET, libc::SO_TIMESTAMP, 1) {
        tracing::debug!("SO_TIMESTAMP unavailable: {e}");
    }
    Ok(())
}

/// Asks for `want` bytes of receive buffer; returns what the kernel reports it got.
pub(crate) fn size_receive_buffer(s: &Socket, want: usize) -> usize {
    let v = want.min(i32::MAX as usize / 2) as libc::c_int;
    #[cfg(target_os = "linux")]
    let forced = setsockopt_int(s, libc::SOL_SOCKET, libc::SO_RCVBUFFORCE, v).is_ok();
    #[cfg(not(target_os = "linux"))]
    let forced = false;
    if !forced {
        // capped by the kernel at net.core.rmem_max
        if let Err(e) = s.set_recv_buffer_size(v as usize) {
            tracing::warn!("setting SO_RCVBUF to {want}: {e}");
        }
    }
    let got = s.recv_buffer_size().unwrap_or(0);
    // Linux doubles the value for bookkeeping and reports the doubled figure.
    if cfg!(target_os = "linux") {
        got / 2
    } else {
        got
    }
}

/// Makes a blocked [`recv_datagram`] return.
pub(crate) fn wake(s: &Socket) {
    // SAFETY: valid fd. On Linux shutdown wakes a blocked recvmsg on a UDP socket; elsewhere the
    // read timeout does.
    unsafe {
        libc::shutdown(s.as_raw_fd(), libc::SHUT_RDWR);
    }
}

pub(crate) fn recv_datagram(s: &Socket, buf: &mut [u8]) -> io::Result<Received> {
    // SAFETY: all-zero is a valid sockaddr_in / msghdr.
    let mut addr: libc::sockaddr_in = unsafe { std::mem::zeroed() };
    let mut iov = libc::iovec {
        iov_base: buf.as_mut_ptr().cast(),
        iov_len: buf.len(),
    };
    let mut control = [0u64; 16]; // 8-byte aligned room for a timeval and a u32 cmsg
    let mut msg: libc::msghdr = unsafe { std::mem::zeroed() };
    msg.msg_name = (&mut addr as *mut libc::sockaddr_in).cast();
    msg.msg_namelen = std::mem::size_of::<libc::sockaddr_in>() as libc::socklen_t;
    msg.msg_iov = &mut iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.as_mut_ptr().cast();
    msg.msg_controllen = std::mem::size_of_val(&control) as _;
    // SAFETY: msg points at live buffers of the sizes given.
    let n = unsafe { libc::recvmsg(s.as_raw_fd(), &mut msg, 0) };
    if n < 0 {
        return Err(io::Error::last_os_error());
    }
    let mut recv_utime = None;
    let mut kernel_drops = None;
    // SAFETY: the CMSG macros walk the control buffer the kernel filled, within msg_controllen.
    unsafe {
        let mut c = libc::CMSG_FIRSTHDR(&msg);
        while !c.is_null() {
            let data = libc::CMSG_DATA(c);
            if (*c).cmsg_level == libc::SOL_SOCKET && (*c).cmsg_type == libc::SCM_TIMESTAMP {
                let tv: libc::timeval = std::ptr::read_unaligned(data.cast());
                recv_utime = Some(tv.tv_sec as i64 * 1_000_000 + tv.tv_usec as i64);
            }
            #[cfg(target_os = "linux")]
            if (*c).cmsg_level == libc::SOL_SOCKET && (*c).cmsg_type == libc::SO_RXQ_OVFL {
                kernel_drops = Some(std::ptr::read_unaligned(data.cast::<u32>()));
            }
            c = libc::CMSG_NXTHDR(&msg, c);
        }
    }
    let from = SocketAddrV4::new(
        Ipv4Addr::from(u32::from_be(addr.sin_addr.s_addr)),
        u16::from_be(addr.sin_port),
    );
    Ok(Received {
        len: n as usize,
        from,
        recv_utime: recv_utime.unwrap_or_else(crate::clock::now_utime),
        kernel_drops,
    })
}
