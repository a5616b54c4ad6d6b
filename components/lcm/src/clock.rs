//! The bus's clock: wall-clock microseconds since the Unix epoch, as LCM's `utime` and
//! `recv_utime` are.

/// Wall-clock microseconds since the Unix epoch.
pub fn now_utime() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros() as i64)
        .unwrap_or(0)
}
