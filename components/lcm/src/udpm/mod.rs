//! The `udpm://` provider: LCM over UDP multicast, wire-compatible with lcm-proj/lcm.
//!
//! Sending uses its own socket (TTL from the URL, multicast loopback on, so processes on this
//! host, including this one, receive). Receiving binds `INADDR_ANY:port` with `SO_REUSEADDR`
//! (plus `SO_REUSEPORT` on the BSDs, as LCM does) so it shares the port with other LCM
//! processes, joins the group on the first subscription, and runs a dedicated thread that drains
//! the socket into the subscriber queues. The kernel buffer is sized generously (32 MiB asked;
//! the kernel caps `SO_RCVBUF` at `net.core.rmem_max` unless the process may use
//! `SO_RCVBUFFORCE`) so bursts of large fragmented messages are not lost while the thread works.

pub mod reassembly;
pub mod wire;

mod socket;

use crate::LcmError;
use crate::dispatch::{Dispatcher, WhenFull, bump};
use crate::ratelimit::RateLimit;
use crate::url::UdpmParams;
use reassembly::{Limits, Outcome, Reassembler};
use socket2::{Domain, Protocol, SockAddr, Socket, Type};
use std::io::IoSlice;
use std::net::{Ipv4Addr, SocketAddrV4};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Receive buffer asked for when the URL gives no `recv_buf_size`.
pub const DEFAULT_RECV_BUF: usize = 32 << 20;

#[derive(Debug)]
struct Sender {
    socket: Socket,
    seqno: u32,
}

#[derive(Debug)]
pub(crate) struct Udpm {
    params: UdpmParams,
    dest: SockAddr,
    sender: Mutex<Sender>,
    recv_socket: Arc<Socket>,
    receiving: Mutex<Option<JoinHandle<()>>>,
    stop: Arc<AtomicBool>,
    dispatcher: Arc<Dispatcher>,
}

impl Udpm {
    pub fn new(params: UdpmParams, dispatcher: Arc<Dispatcher>) -> Result<Self, LcmError> {
        let dest_v4 = SocketAddrV4::new(params.group, params.port);
        let dest = SockAddr::from(dest_v4);
        let new_socket = || {
            Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))
                .map_err(|e| LcmError::io("creating UDP socket", e))
        };

        // Fail early, with the kernel's reason, when there is no route to the group.
        let probe = new_socket()?;
        probe.connect(&dest).map_err(|e| {
            LcmError::io(
                format!(
                    "no route to {dest_v4} (a multicast route is needed, e.g. \
                     `ip route add 224.0.0.0/4 dev lo`)"
                ),
                e,
            )
        })?;
        drop(probe);

        let send = new_socket()?;
        send.set_multicast_ttl_v4(params.ttl as u32)
            .map_err(|e| LcmError::io("setting IP_MULTICAST_TTL", e))?;
        send.set_multicast_loop_v4(true)
            .map_err(|e| LcmError::io("setting IP_MULTICAST_LOOP", e))?;

        let recv = new_socket()?;
        recv.set_reuse_address(true)
            .map_err(|e| LcmError::io("setting SO_REUSEADDR", e))?;
        #[cfg(any(target_os = "macos", target_os = "ios", target_os = "freebsd"))]
        recv.set_reuse_port(true)
            .map_err(|e| LcmError::io("setting SO_REUSEPORT", e))?;
        socket::prepare_receive(&recv)?;
        let want = params.recv_buf_size.unwrap_or(DEFAULT_RECV_BUF);
        let got = socket::size_receive_buffer(&recv, want);
        bump(&dispatcher.stats.recv_buf_bytes, got as u64);
        // Linux reports twice the usable size it was asked for; compare like with like.
        if got < want {
            let msg = "UDP receive buffer smaller than requested; raise net.core.rmem_max \
                       (or run with CAP_NET_ADMIN) to avoid losing bursts";
            if params.recv_buf_size.is_some() {
                tracing::warn!(requested = want, got, "{msg}");
            } else {
                tracing::info!(requested = want, got, "{msg}");
            }
        } else {
            tracing::debug!(requested = want, got, "UDP receive buffer");
        }
        recv.bind(&SockAddr::from(SocketAddrV4::new(
            Ipv4Addr::UNSPECIFIED,
            params.port,
        )))
        .map_err(|e| LcmError::io(format!("binding UDP port {}", params.port), e))?;
        // Lets shutdown wake the thread even where shutdown(2) does not interrupt recvmsg.
        recv.set_read_timeout(Some(Duration::from_millis(250)))
            .map_err(|e| LcmError::io("setting SO_RCVTIMEO", e))?;

        Ok(Udpm {
            params,
            dest,
            sender: Mutex::new(Sender {
                socket: send,
                seqno: 0,
            }),
            recv_socket: Arc::new(recv),
            receiving: Mutex::new(None),
            stop: Arc::new(AtomicBool::new(false)),
            dispatcher,
        })
    }

    /// Joins the group and starts the receive thread (once).
    pub fn ensure_receiving(&self) -> Result<(), LcmError> {
        let mut guard = self.receiving.lock().unwrap_or_else(|e| e.into_inner());
        if guard.is_some() {
            return Ok(());
        }
        self.recv_socket
            .join_multicast_v4(&self.params.group, &Ipv4Addr::UNSPECIFIED)
            .map_err(|e| {
                LcmError::io(format!("joining multicast group {}", self.params.group), e)
            })?;
        let (sock, d, stop) = (
            self.recv_socket.clone(),
            self.dispatcher.clone(),
            self.stop.clone(),
        );
        let h = std::thread::Builder::new()
            .name("lcm-udpm-recv".into())
            .spawn(move || receive_loop(&sock, &d, &stop))
            .map_err(|e| LcmError::io("starting the receive thread", e))?;
        *guard = Some(h);
        Ok(())
    }

    pub fn publish(&self, channel: &str, data: &[u8]) -> Result<(), LcmError> {
        if data.len() > wire::MAX_MESSAGE_SIZE {
            return Err(LcmError::MessageTooLarge {
                size: data.len(),
                max: wire::MAX_MESSAGE_SIZE,
            });
        }
        // One lock for the whole message: its fragments go out together and seqnos are unique.
        let mut s = self.sender.lock().unwrap_or_else(|e| e.into_inner());
        let seqno = s.seqno;
        s.seqno = s.seqno.wrapping_add(1);
        let send = |bufs: &[IoSlice<'_>]| -> Result<(), LcmError> {
            let want: usize = bufs.iter().map(|b| b.len()).sum();
            let sent = s
                .socket
                .send_to_vectored(bufs, &self.dest)
                .map_err(|e| LcmError::io(format!("sending to {channel}"), e))?;
            if sent != want {
                return Err(LcmError::io(
                    "sending",
                    std::io::Error::other(format!("short send: {sent} of {want} bytes")),
                ));
            }
            Ok(())
        };
        if wire::fits_short(channel, data.len()) {
            let h = wire::short_header(seqno);
            return send(&[
                IoSlice::new(&h),
                IoSlice::new(channel.as_bytes()),
                IoSlice::new(&[0]),
                IoSlice::new(data),
            ]);
        }
        let plans = wire::plan_fragments(seqno, channel.len(), data.len()).ok_or(
            LcmError::MessageTooLarge {
                size: data.len(),
                max: wire::MAX_MESSAGE_SIZE,
            },
        )?;
        for p in plans {
            let mut h = [0u8; wire::FRAGMENT_HEADER_LEN];
            p.header.write(&mut h);
            let body = &data[p.data];
            if p.with_channel {
                send(&[
                    IoSlice::new(&h),
                    IoSlice::new(channel.as_bytes()),
                    IoSlice::new(&[0]),
                    IoSlice::new(body),
                ])?;
            } else {
                send(&[IoSlice::new(&h), IoSlice::new(body)])?;
            }
        }
        Ok(())
    }

    pub fn shutdown(&self) {
        self.stop.store(true, Ordering::Release);
        let handle = self
            .receiving
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        if let Some(h) = handle {
            socket::wake(&self.recv_socket);
            let _ = h.join();
        }
    }
}

fn receive_loop(sock: &Socket, d: &Dispatcher, stop: &AtomicBool) {
    let mut buf = vec![0u8; 65536];
    let mut reasm: Reassembler<SocketAddrV4> = Reassembler::new(Limits::default());
    let mut counted = reassembly::ReassemblyCounters::default();
    let mut kernel_drops: Option<u32> = None;
    let bad_warn = RateLimit::new(Duration::from_secs(1));
    let err_warn = RateLimit::new(Duration::from_secs(1));
    while !stop.load(Ordering::Acquire) {
        let r = match socket::recv_datagram(sock, &mut buf) {
            Ok(r) => r,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                continue;
            }
            Err(e) => {
                if let Some(suppressed) = err_warn.check() {
                    tracing::warn!(suppressed, "receiving LCM datagram: {e}");
                }
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
        };
        if let Some(total) = r.kernel_drops {
            // SO_RXQ_OVFL reports a running total for the socket
            let prev = kernel_drops.replace(total).unwrap_or(0);
            let lost = total.wrapping_sub(prev);
            if lost > 0 {
                bump(&d.stats.dropped_kernel, lost as u64);
                if let Some(suppressed) = bad_warn.check() {
                    tracing::warn!(
                        lost,
                        suppressed,
                        "kernel dropped LCM datagrams: receive buffer full"
                    );
                }
            }
        }
        if r.len == 0 && stop.load(Ordering::Acquire) {
            break;
        }
        let dgram = &buf[..r.len];
        match wire::parse(dgram) {
            Ok(wire::Datagram::Short {
                channel, payload, ..
            }) => {
                d.dispatch(
                    channel,
                    payload.to_vec(),
                    r.recv_utime,
                    Some(r.from),
                    WhenFull::Drop,
                );
            }
            Ok(wire::Datagram::Fragment { header, body }) => {
                match reasm.accept(&r.from, &header, body) {
                    Outcome::Complete { channel, data } => {
                        d.dispatch(&channel, data, r.recv_utime, Some(r.from), WhenFull::Drop)
                    }
                    Outcome::Pending | Outcome::Duplicate => {}
                    Outcome::Rejected(why) => {
                        bump(&d.stats.dropped_bad_fragment, 1);
                        if let Some(suppressed) = bad_warn.check() {
                            tracing::warn!(from = %r.from, ?why, suppressed, "invalid LCM fragment dropped");
                        }
                    }
                }
            }
            Err(why) => {
                bump(&d.stats.dropped_bad_datagram, 1);
                if let Some(suppressed) = bad_warn.check() {
                    tracing::warn!(from = %r.from, ?why, len = r.len, suppressed, "non-LCM datagram dropped");
                }
            }
        }
        let c = reasm.counters();
        let gave_up = (c.evicted - counted.evicted) + (c.superseded - counted.superseded);
        if gave_up > 0 {
            bump(&d.stats.dropped_incomplete, gave_up);
            counted = c;
        }
    }
}
