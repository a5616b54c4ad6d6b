//! Whom a node takes commands from. LCM multicast has no authentication: any process on the
//! network may publish on FRANKA_COMMAND or TELEOP. Two commanders at once (a second attractor,
//! a second teacher, `up` in one terminal and a node in another) would have the robot alternate
//! between two streams. A node follows one at a time: the first it hears, until that one has
//! been silent for `handover_ms`; another meanwhile is refused and reported. Where `sources` is
//! configured, only senders in it are heard at all. The shim arbitrates FRANKA_COMMAND and
//! FRANKA_GRIPPER_COMMAND this way, the attractor TELEOP.
//!
//! A sender is the UDP source (address and port) of the datagram: each bus instance sends from
//! its own socket. In-process buses (memq, file) have no sender; their commands are admitted.

use std::net::{Ipv4Addr, SocketAddrV4};

/// An IPv4 network, `a.b.c.d` or `a.b.c.d/len`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ipv4Net {
    pub addr: Ipv4Addr,
    pub len: u8,
}

impl Ipv4Net {
    pub fn parse(s: &str) -> Option<Ipv4Net> {
        let (a, len) = match s.split_once('/') {
            Some((a, l)) => (a, l.parse::<u8>().ok().filter(|l| *l <= 32)?),
            None => (s, 32),
        };
        Some(Ipv4Net {
            addr: a.parse().ok()?,
            len,
        })
    }

    pub fn contains(&self, ip: Ipv4Addr) -> bool {
        let mask = u32::MAX.checked_shl(32 - u32::from(self.len)).unwrap_or(0);
        u32::from(ip) & mask == u32::from(self.addr) & mask
    }
}

/// Whether a command is taken, and why not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admission {
    Admitted,
    /// Another sender is commanding; this one is refused until that one falls silent.
    SecondCommander {
        sender: SocketAddrV4,
        commander: SocketAddrV4,
    },
    /// Not among the configured sources.
    NotAllowed(SocketAddrV4),
}

/// The arbitration: pure, on injected time.
#[derive(Debug, Clone)]
pub struct Commander {
    sources: Vec<Ipv4Net>,
    handover_us: i64,
    current: Option<(SocketAddrV4, i64)>,
}

impl Commander {
    pub fn new(sources: Vec<Ipv4Net>, handover_ms: f64) -> Self {
        Commander {
            sources,
            handover_us: (handover_ms * 1e3) as i64,
            current: None,
        }
    }

    /// The sender followed now, if any.
    pub fn current(&self) -> Option<SocketAddrV4> {
        self.current.map(|(s, _)| s)
    }

    /// Decides on one command from `sender` at `now_us`.
    pub fn admit(&mut self, now_us: i64, sender: Option<SocketAddrV4>) -> Admission {
        let Some(sender) = sender else {
            return Admission::Admitted;
        };
        if !self.sources.is_empty() && !self.sources.iter().any(|n| n.contains(*sender.ip())) {
            return Admission::NotAllowed(sender);
        }
        match self.current {
            Some((c, last)) if c != sender && now_us - last <= self.handover_us => {
                Admission::SecondCommander {
                    sender,
                    commander: c,
                }
            }
            _ => {
                self.current = Some((sender, now_us));
                Admission::Admitted
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(ip: [u8; 4], port: u16) -> Option<SocketAddrV4> {
        Some(SocketAddrV4::new(Ipv4Addr::from(ip), port))
    }

    #[test]
    fn one_commander_at_a_time_until_it_falls_silent() {
        let mut c = Commander::new(Vec::new(), 500.0);
        let (a, b) = (at([10, 0, 0, 1], 4000), at([10, 0, 0, 1], 4001));
        assert_eq!(c.admit(0, a), Admission::Admitted);
        assert_eq!(c.admit(10_000, a), Admission::Admitted);
        assert!(matches!(
            c.admit(20_000, b),
            Admission::SecondCommander { .. }
        ));
        assert_eq!(c.admit(30_000, a), Admission::Admitted);
        // a silent for more than the handover: b takes over.
        assert_eq!(c.admit(531_000, b), Admission::Admitted);
        assert_eq!(c.current(), b);
        assert!(matches!(
            c.admit(540_000, a),
            Admission::SecondCommander { .. }
        ));
        // In-process buses have no sender: always admitted.
        assert_eq!(c.admit(540_000, None), Admission::Admitted);
    }

    #[test]
    fn only_configured_sources_are_heard() {
        let nets = ["192.168.1.0/24", "10.0.0.7"]
            .iter()
            .map(|s| Ipv4Net::parse(s).unwrap())
            .collect();
        let mut c = Commander::new(nets, 500.0);
        let mut c2 = c.clone();
        assert_eq!(c.admit(0, at([192, 168, 1, 20], 1)), Admission::Admitted);
        assert_eq!(c2.admit(0, at([10, 0, 0, 7], 1)), Admission::Admitted);
        assert!(matches!(
            c.admit(0, at([10, 0, 0, 8], 1)),
            Admission::NotAllowed(_)
        ));
        assert!(matches!(
            c.admit(0, at([192, 168, 2, 20], 1)),
            Admission::NotAllowed(_)
        ));
        for bad in ["10.0.0", "10.0.0.1/33", "x", "1.2.3.4/"] {
            assert!(Ipv4Net::parse(bad).is_none(), "{bad}");
        }
        assert!(
            Ipv4Net::parse("0.0.0.0/0")
                .unwrap()
                .contains(Ipv4Addr::new(8, 8, 8, 8))
        );
    }
}
