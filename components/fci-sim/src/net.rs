//! TCP framing and the accept loop shared by the robot and the gripper server.
//!
//! Both protocols frame a message as a header (`command`, `command_id`, `size` with the header
//! counted) and a payload; only the width of `command` differs, which [`HeaderLayout`] covers.
//! Reads use a short socket timeout so a server thread notices shutdown, and a timeout can cut
//! a message in half, so bytes are buffered until a whole message is there.

use std::io::{self, ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use franka::wire::HeaderLayout;

/// How long a blocking socket read waits before the thread looks at the stop flag again.
pub(crate) const POLL: Duration = Duration::from_millis(20);

/// The client's own upper bound on a message (`tcp.rs`); anything larger is a broken stream.
const MAX_MESSAGE: usize = 16 * 1024 * 1024;

/// One request: its header fields and payload.
#[derive(Debug)]
pub(crate) struct Message {
    pub command: u32,
    pub command_id: u32,
    pub payload: Vec<u8>,
}

/// Reads whole messages off `stream` and hands each to `handle` until the peer closes the
/// connection, its stream breaks or `stop` is set.
pub(crate) fn for_each_message(
    stream: &mut TcpStream,
    layout: HeaderLayout,
    stop: &AtomicBool,
    peer: SocketAddr,
    mut handle: impl FnMut(&mut TcpStream, Message),
) {
    let mut reader = FrameReader::new(layout);
    while !stop.load(Ordering::Relaxed) {
        match reader.poll(stream) {
            Ok(Some(message)) => handle(stream, message),
            Ok(None) => {}
            Err(e) => {
                tracing::debug!("fci-sim: connection from {peer} ends: {e}");
                return;
            }
        }
    }
}

/// Collects bytes off a stream until whole messages can be cut from them.
#[derive(Debug)]
pub(crate) struct FrameReader {
    layout: HeaderLayout,
    buf: Vec<u8>,
}

impl FrameReader {
    pub(crate) fn new(layout: HeaderLayout) -> FrameReader {
        FrameReader {
            layout,
            buf: Vec::new(),
        }
    }

    /// The next whole message, `Ok(None)` if none arrived within the socket's read timeout,
    /// `Err` once the peer closed the connection or sent a malformed header.
    pub(crate) fn poll(&mut self, stream: &mut TcpStream) -> io::Result<Option<Message>> {
        if let Some(message) = self.take()? {
            return Ok(Some(message));
        }
        let mut chunk = [0u8; 4096];
        match stream.read(&mut chunk) {
            Ok(0) => Err(io::Error::from(ErrorKind::UnexpectedEof)),
            Ok(n) => {
                self.buf.extend_from_slice(&chunk[..n]);
                self.take()
            }
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) =>
            {
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }

    fn take(&mut self) -> io::Result<Option<Message>> {
        let header_len = self.layout.header_len();
        let Some((command, command_id, size)) = self.layout.decode_header(&self.buf) else {
            return Ok(None);
        };
        let size = size as usize;
        if !(header_len..=MAX_MESSAGE).contains(&size) {
            return Err(io::Error::new(
                ErrorKind::InvalidData,
                format!("message size {size}"),
            ));
        }
        if self.buf.len() < size {
            return Ok(None);
        }
        let payload = self.buf[header_len..size].to_vec();
        self.buf.drain(..size);
        Ok(Some(Message {
            command,
            command_id,
            payload,
        }))
    }
}

/// Writes one message in one `write_all`, so replies from two threads never interleave.
pub(crate) fn write_message(
    mut stream: &TcpStream,
    layout: HeaderLayout,
    command: u32,
    command_id: u32,
    payload: &[u8],
) -> io::Result<()> {
    let mut message = layout.encode_header(command, command_id, payload.len());
    message.extend_from_slice(payload);
    stream.write_all(&message)
}

/// Serves one connection at a time until `stop` is set; the next connection is taken once
/// `serve` returns, so a client can reconnect (franka-rs's version probe does).
pub(crate) fn accept_loop(
    listener: TcpListener,
    stop: &AtomicBool,
    mut serve: impl FnMut(TcpStream, SocketAddr),
) {
    if let Err(e) = listener.set_nonblocking(true) {
        tracing::error!("fci-sim: listener: {e}");
        return;
    }
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, peer)) => {
                let setup = stream
                    .set_nonblocking(false)
                    .and_then(|()| stream.set_read_timeout(Some(POLL)))
                    .and_then(|()| stream.set_nodelay(true));
                match setup {
                    Ok(()) => serve(stream, peer),
                    Err(e) => tracing::warn!("fci-sim: accepted socket: {e}"),
                }
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::sleep(POLL / 4),
            Err(e) => {
                tracing::warn!("fci-sim: accept: {e}");
                std::thread::sleep(POLL);
            }
        }
    }
}
