//! LCM URLs: `provider://network?key=value&...`, as lcm-proj/lcm parses them.

use crate::LcmError;
use std::net::Ipv4Addr;

/// The URL used when none is given and `LCM_DEFAULT_URL` is unset.
pub const DEFAULT_URL: &str = "udpm://239.255.76.67:7667?ttl=0";

/// A parsed provider URL.
#[derive(Debug, Clone, PartialEq)]
pub enum Url {
    Udpm(UdpmParams),
    Memq,
    File(FileParams),
}

/// `udpm://group:port?ttl=N&recv_buf_size=B`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UdpmParams {
    pub group: Ipv4Addr,
    pub port: u16,
    pub ttl: u8,
    /// Requested kernel receive buffer in bytes; `None` means fluentpick's default.
    pub recv_buf_size: Option<usize>,
}

/// Open mode of a `file://` bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileMode {
    Read,
    Write,
    Append,
}

/// `file://path?mode=r|w|a&speed=S`.
#[derive(Debug, Clone, PartialEq)]
pub struct FileParams {
    pub path: std::path::PathBuf,
    pub mode: FileMode,
    /// Playback speed factor; 0 plays as fast as possible.
    pub speed: f64,
}

impl Url {
    /// Parses `url`; the empty string means `LCM_DEFAULT_URL` or [`DEFAULT_URL`]. Injected
    /// faults (`fault_*` options, [`crate::Faults`]) are accepted and left out.
    pub fn parse(url: &str) -> Result<Url, LcmError> {
        Url::parse_with_faults(url).map(|(u, _)| u)
    }

    /// As [`Url::parse`], with the injected faults the URL asks for.
    pub fn parse_with_faults(url: &str) -> Result<(Url, crate::Faults), LcmError> {
        let owned;
        let url = if url.is_empty() {
            owned = std::env::var("LCM_DEFAULT_URL")
                .ok()
                .filter(|u| !u.is_empty())
                .unwrap_or_else(|| DEFAULT_URL.to_string());
            owned.as_str()
        } else {
            url
        };
        let bad = |why: &str| LcmError::InvalidUrl {
            url: url.to_string(),
            why: why.to_string(),
        };
        let (provider, rest) = url.split_once("://").ok_or_else(|| bad("missing `://`"))?;
        let (network, query) = match rest.split_once('?') {
            Some((n, q)) => (n, q),
            None => (rest, ""),
        };
        let mut opts = Vec::new();
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (k, v) = pair
                .split_once('=')
                .ok_or_else(|| bad("option without `=`"))?;
            opts.push((k, v));
        }
        let faults = crate::Faults::take_from(&mut opts, |why| bad(why))?;
        let url = match provider {
            "udpm" => {
                let mut p = UdpmParams {
                    group: Ipv4Addr::new(239, 255, 76, 67),
                    port: 7667,
                    ttl: 0,
                    recv_buf_size: None,
                };
                if !network.is_empty() {
                    let (addr, port) = match network.split_once(':') {
                        Some((a, p)) => (a, Some(p)),
                        None => (network, None),
                    };
                    p.group = addr.parse().map_err(|_| bad("bad multicast address"))?;
                    if let Some(port) = port {
                        p.port = port.parse().map_err(|_| bad("bad port"))?;
                    }
                }
                if !p.group.is_multicast() {
                    return Err(bad("address is not a multicast group (224.0.0.0/4)"));
                }
                for (k, v) in opts {
                    match k {
                        "ttl" => p.ttl = v.parse().map_err(|_| bad("bad ttl (0..=255)"))?,
                        "recv_buf_size" => {
                            p.recv_buf_size = Some(v.parse().map_err(|_| bad("bad recv_buf_size"))?)
                        }
                        // obsolete in lcm-proj/lcm too; accepted for compatibility
                        "transmit_only" => {}
                        _ => return Err(bad(&format!("unknown udpm option `{k}`"))),
                    }
                }
                Ok(Url::Udpm(p))
            }
            "memq" => {
                if let Some((k, _)) = opts.first() {
                    return Err(bad(&format!("unknown memq option `{k}`")));
                }
                Ok(Url::Memq)
            }
            "file" => {
                if network.is_empty() {
                    return Err(bad("missing file path"));
                }
                let mut p = FileParams {
                    path: network.into(),
                    mode: FileMode::Read,
                    speed: 1.0,
                };
                for (k, v) in opts {
                    match k {
                        "mode" => {
                            p.mode = match v {
                                "r" => FileMode::Read,
                                "w" => FileMode::Write,
                                "a" => FileMode::Append,
                                _ => return Err(bad("mode must be r, w or a")),
                            }
                        }
                        "speed" => {
                            p.speed = v.parse().map_err(|_| bad("bad speed"))?;
                            if !(p.speed >= 0.0 && p.speed.is_finite()) {
                                return Err(bad("speed must be finite and >= 0"));
                            }
                        }
                        _ => return Err(bad(&format!("unknown file option `{k}`"))),
                    }
                }
                Ok(Url::File(p))
            }
            other => Err(bad(&format!(
                "unknown provider `{other}` (udpm, memq, file)"
            ))),
        };
        Ok((url?, faults))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn udpm_defaults_and_options() {
        let Url::Udpm(p) = Url::parse("udpm://").unwrap() else {
            panic!()
        };
        assert_eq!(
            (p.group, p.port, p.ttl, p.recv_buf_size),
            (Ipv4Addr::new(239, 255, 76, 67), 7667, 0, None)
        );
        let Url::Udpm(p) = Url::parse("udpm://239.1.2.3:1234?ttl=1&recv_buf_size=4194304").unwrap()
        else {
            panic!()
        };
        assert_eq!(
            (p.group, p.port, p.ttl, p.recv_buf_size),
            (Ipv4Addr::new(239, 1, 2, 3), 1234, 1, Some(4194304))
        );
        assert_eq!(
            Url::parse(DEFAULT_URL).unwrap(),
            Url::parse("udpm://239.255.76.67:7667").unwrap()
        );
    }

    #[test]
    fn fault_options_are_taken_out_for_any_provider() {
        let (u, f) = Url::parse_with_faults("memq://?fault_drop=0.05&fault_seed=9").unwrap();
        assert_eq!(u, Url::Memq);
        assert_eq!(
            (f.drop, f.duplicate, f.reorder, f.seed),
            (0.05, 0.0, 0.0, 9)
        );
        let (u, f) =
            Url::parse_with_faults("udpm://239.1.2.3:1234?ttl=0&fault_reorder=0.1").unwrap();
        assert!(matches!(u, Url::Udpm(p) if p.port == 1234));
        assert_eq!(f.reorder, 0.1);
        for bad in [
            "memq://?fault_drop=1.5",
            "memq://?fault_dup=-0.1",
            "memq://?fault_drop=0.6&fault_dup=0.6",
            "memq://?fault_seed=x",
        ] {
            assert!(Url::parse_with_faults(bad).is_err(), "{bad}");
        }
        assert!(!Url::parse_with_faults("memq://").unwrap().1.any());
    }

    #[test]
    fn rejects_bad_urls() {
        for u in [
            "udpm",
            "udpm://10.0.0.1:7667",
            "udpm://239.1.1.1:99999",
            "udpm://?ttl=300",
            "udpm://?bogus=1",
            "tcpq://",
            "file://",
            "file:///x?mode=q",
            "file:///x?speed=-1",
        ] {
            assert!(Url::parse(u).is_err(), "{u}");
        }
    }

    #[test]
    fn file_urls() {
        let Url::File(p) = Url::parse("file:///tmp/a.lcm?mode=w&speed=0").unwrap() else {
            panic!()
        };
        assert_eq!(p.path, std::path::PathBuf::from("/tmp/a.lcm"));
        assert_eq!(p.mode, FileMode::Write);
        assert_eq!(p.speed, 0.0);
        assert_eq!(Url::parse("memq://").unwrap(), Url::Memq);
    }
}
