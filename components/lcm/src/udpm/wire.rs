//! The LCM UDP multicast datagram formats (lcm-proj/lcm `lcm_udpm.c`).
//!
//! Short: `"LC02" seqno channel NUL payload`. Fragment: `"LC03" seqno msg_size fragment_offset
//! fragment_no fragments_in_msg`, then (fragment 0 only) `channel NUL`, then payload bytes.

/// Magic of a single-datagram message ("LC02").
pub const MAGIC_SHORT: u32 = 0x4c43_3032;
/// Magic of a fragment ("LC03").
pub const MAGIC_FRAGMENT: u32 = 0x4c43_3033;
pub const SHORT_HEADER_LEN: usize = 8;
pub const FRAGMENT_HEADER_LEN: usize = 20;
/// Largest UDP payload over IPv4.
pub const MAX_DATAGRAM: usize = 65507;
/// Largest `channel + NUL + payload` sent as a short message (C: LCM_SHORT_MESSAGE_MAX_SIZE).
pub const SHORT_MESSAGE_MAX: usize = MAX_DATAGRAM - SHORT_HEADER_LEN;
/// Bytes after the header in each fragment, as C sends them (LCM_FRAGMENT_MAX_PAYLOAD).
pub const FRAGMENT_PAYLOAD: usize = MAX_DATAGRAM - FRAGMENT_HEADER_LEN;
/// Longest channel name LCM allows.
pub const MAX_CHANNEL_LEN: usize = 63;
/// Largest message LCM receivers accept.
pub const MAX_MESSAGE_SIZE: usize = 1 << 28;

/// The header of an `LC03` fragment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FragmentHeader {
    pub seqno: u32,
    pub msg_size: u32,
    pub fragment_offset: u32,
    pub fragment_no: u16,
    pub fragments_in_msg: u16,
}

impl FragmentHeader {
    pub fn write(&self, out: &mut [u8; FRAGMENT_HEADER_LEN]) {
        out[0..4].copy_from_slice(&MAGIC_FRAGMENT.to_be_bytes());
        out[4..8].copy_from_slice(&self.seqno.to_be_bytes());
        out[8..12].copy_from_slice(&self.msg_size.to_be_bytes());
        out[12..16].copy_from_slice(&self.fragment_offset.to_be_bytes());
        out[16..18].copy_from_slice(&self.fragment_no.to_be_bytes());
        out[18..20].copy_from_slice(&self.fragments_in_msg.to_be_bytes());
    }
}

/// A datagram, classified but not yet reassembled.
#[derive(Debug, PartialEq, Eq)]
pub enum Datagram<'a> {
    Short {
        seqno: u32,
        channel: &'a str,
        payload: &'a [u8],
    },
    /// `body` is everything after the 20-byte header (fragment 0 still starts with the channel).
    Fragment {
        header: FragmentHeader,
        body: &'a [u8],
    },
}

/// Why a datagram is not LCM.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BadDatagram {
    TooShort,
    BadMagic,
    /// Missing NUL, longer than 63 bytes, or not UTF-8.
    BadChannel,
}

fn be32(b: &[u8]) -> u32 {
    u32::from_be_bytes([b[0], b[1], b[2], b[3]])
}

/// Splits `channel NUL rest`; the channel must be at most 63 bytes of UTF-8.
pub fn split_channel(bytes: &[u8]) -> Option<(&str, &[u8])> {
    let limit = bytes.len().min(MAX_CHANNEL_LEN + 1);
    let nul = bytes[..limit].iter().position(|&b| b == 0)?;
    let channel = std::str::from_utf8(&bytes[..nul]).ok()?;
    Some((channel, &bytes[nul + 1..]))
}

/// Classifies one received datagram.
pub fn parse(dgram: &[u8]) -> Result<Datagram<'_>, BadDatagram> {
    if dgram.len() < SHORT_HEADER_LEN {
        return Err(BadDatagram::TooShort);
    }
    match be32(&dgram[0..4]) {
        MAGIC_SHORT => {
            let (channel, payload) =
                split_channel(&dgram[SHORT_HEADER_LEN..]).ok_or(BadDatagram::BadChannel)?;
            Ok(Datagram::Short {
                seqno: be32(&dgram[4..8]),
                channel,
                payload,
            })
        }
        MAGIC_FRAGMENT => {
            if dgram.len() < FRAGMENT_HEADER_LEN {
                return Err(BadDatagram::TooShort);
            }
            let header = FragmentHeader {
                seqno: be32(&dgram[4..8]),
                msg_size: be32(&dgram[8..12]),
                fragment_offset: be32(&dgram[12..16]),
                fragment_no: u16::from_be_bytes([dgram[16], dgram[17]]),
                fragments_in_msg: u16::from_be_bytes([dgram[18], dgram[19]]),
            };
            Ok(Datagram::Fragment {
                header,
                body: &dgram[FRAGMENT_HEADER_LEN..],
            })
        }
        _ => Err(BadDatagram::BadMagic),
    }
}

/// Whether `channel` + `data` fit in one short datagram.
pub fn fits_short(channel: &str, data_len: usize) -> bool {
    channel.len() + 1 + data_len <= SHORT_MESSAGE_MAX
}

/// The short datagram header (the channel, NUL and payload follow).
pub fn short_header(seqno: u32) -> [u8; SHORT_HEADER_LEN] {
    let mut h = [0u8; SHORT_HEADER_LEN];
    h[0..4].copy_from_slice(&MAGIC_SHORT.to_be_bytes());
    h[4..8].copy_from_slice(&seqno.to_be_bytes());
    h
}

/// One fragment to send: header, whether the channel goes first, and the data range.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FragmentPlan {
    pub header: FragmentHeader,
    pub with_channel: bool,
    pub data: std::ops::Range<usize>,
}

/// Splits a message as C does: `ceil((channel + 1 + len) / 65487)` fragments of 65487 bytes
/// after the header, fragment 0 carrying `channel NUL` before its share of the data.
/// `None` when more than 65535 fragments would be needed.
pub fn plan_fragments(
    seqno: u32,
    channel_len: usize,
    data_len: usize,
) -> Option<Vec<FragmentPlan>> {
    plan_fragments_sized(seqno, channel_len, data_len, FRAGMENT_PAYLOAD)
}

/// [`plan_fragments`] with another fragment size (Java uses 64000; tests use small ones).
pub fn plan_fragments_sized(
    seqno: u32,
    channel_len: usize,
    data_len: usize,
    fragment_size: usize,
) -> Option<Vec<FragmentPlan>> {
    assert!(
        fragment_size > channel_len + 1,
        "fragment size must exceed the channel"
    );
    let total = channel_len + 1 + data_len;
    let n = total.div_ceil(fragment_size);
    if n > u16::MAX as usize || data_len > u32::MAX as usize {
        return None;
    }
    let mut plans = Vec::with_capacity(n);
    let first = (fragment_size - channel_len - 1).min(data_len);
    let mut offset = 0;
    for no in 0..n {
        let len = if no == 0 {
            first
        } else {
            fragment_size.min(data_len - offset)
        };
        plans.push(FragmentPlan {
            header: FragmentHeader {
                seqno,
                msg_size: data_len as u32,
                fragment_offset: offset as u32,
                fragment_no: no as u16,
                fragments_in_msg: n as u16,
            },
            with_channel: no == 0,
            data: offset..offset + len,
        });
        offset += len;
    }
    debug_assert_eq!(offset, data_len);
    Some(plans)
}

/// Builds the datagrams of a fragmented message (used by tests and tools; the socket path
/// sends the same bytes with scatter-gather I/O instead of copying).
pub fn encode_fragments(
    seqno: u32,
    channel: &str,
    data: &[u8],
    fragment_size: usize,
) -> Option<Vec<Vec<u8>>> {
    let plans = plan_fragments_sized(seqno, channel.len(), data.len(), fragment_size)?;
    Some(
        plans
            .into_iter()
            .map(|p| {
                let mut h = [0u8; FRAGMENT_HEADER_LEN];
                p.header.write(&mut h);
                let mut d = h.to_vec();
                if p.with_channel {
                    d.extend_from_slice(channel.as_bytes());
                    d.push(0);
                }
                d.extend_from_slice(&data[p.data]);
                d
            })
            .collect(),
    )
}

/// Builds a short datagram.
pub fn encode_short(seqno: u32, channel: &str, data: &[u8]) -> Vec<u8> {
    let mut d = short_header(seqno).to_vec();
    d.extend_from_slice(channel.as_bytes());
    d.push(0);
    d.extend_from_slice(data);
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_round_trip() {
        let d = encode_short(7, "CHAN", b"xyz");
        assert_eq!(&d[..8], &[0x4c, 0x43, 0x30, 0x32, 0, 0, 0, 7]);
        assert_eq!(
            parse(&d),
            Ok(Datagram::Short {
                seqno: 7,
                channel: "CHAN",
                payload: b"xyz"
            })
        );
    }

    #[test]
    fn fragment_plan_matches_c() {
        // 1 MiB on "CH": ceil((3 + 1048576) / 65487) = 17 fragments; fragment 0 holds 65484 data bytes.
        let plans = plan_fragments(1, 2, 1 << 20).unwrap();
        assert_eq!(plans.len(), 17);
        assert_eq!(plans[0].data, 0..65484);
        assert_eq!(plans[1].data, 65484..65484 + 65487);
        assert!(plans.iter().all(|p| p.header.fragments_in_msg == 17));
        assert_eq!(plans.last().unwrap().data.end, 1 << 20);
        // the largest datagram is exactly 65507 bytes
        let frags = encode_fragments(1, "CH", &vec![0u8; 1 << 20], FRAGMENT_PAYLOAD).unwrap();
        assert!(frags.iter().all(|f| f.len() <= MAX_DATAGRAM));
        assert_eq!(frags[0].len(), MAX_DATAGRAM);
    }

    #[test]
    fn short_threshold() {
        assert!(fits_short("A", SHORT_MESSAGE_MAX - 2));
        assert!(!fits_short("A", SHORT_MESSAGE_MAX - 1));
    }

    #[test]
    fn bad_datagrams() {
        assert_eq!(parse(b"LC0"), Err(BadDatagram::TooShort));
        assert_eq!(parse(b"XXXXXXXXXXXX"), Err(BadDatagram::BadMagic));
        assert_eq!(parse(b"LC02\0\0\0\0abc"), Err(BadDatagram::BadChannel));
        let mut long = short_header(0).to_vec();
        long.extend_from_slice(&[b'a'; 64]);
        long.push(0);
        assert_eq!(parse(&long), Err(BadDatagram::BadChannel));
        assert_eq!(parse(b"LC03\0\0\0\0\0\0\0\0"), Err(BadDatagram::TooShort));
    }
}
