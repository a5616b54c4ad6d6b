//! `fluentpick bench bus`: throughput, publish-to-receive latency and loss on memq and on udpm
//! (inside a private network namespace it creates), and `--analyze` for logs recorded by
//! `scripts/bench_bus.sh` beside the reference implementation.
//!
//! Payloads start with `u64 seq, i64 send_utime (wall clock µs), u64 send_ns (monotonic, this
//! process)`, big-endian, as the C peer `scripts/lcm_bench_pub.c` writes the first two.

use anyhow::{Context, bail};
use fluentpick_lcm::Lcm;
use fluentpick_lcm::log::LogReader;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct BenchBusArgs {
    /// Providers to measure: memq, udpm or all.
    #[arg(long, default_value = "all")]
    provider: String,
    /// Small messages per run.
    #[arg(long, default_value_t = 20_000)]
    small: usize,
    /// Size of a small message in bytes.
    #[arg(long, default_value_t = 200)]
    small_size: usize,
    /// Rate of the paced small-message run, Hz.
    #[arg(long, default_value_t = 10_000.0)]
    rate: f64,
    /// 1 MiB messages per run.
    #[arg(long, default_value_t = 40)]
    large: usize,
    /// Rate of the paced large-message run, Hz.
    #[arg(long, default_value_t = 20.0)]
    large_rate: f64,
    /// Analyse logs recorded from the C publisher instead (see scripts/bench_bus.sh).
    #[arg(long, num_args = 1..)]
    analyze: Vec<PathBuf>,
    /// With --analyze: small messages the publisher sent on BENCH_SMALL.
    #[arg(long, default_value_t = 20_000)]
    expect_small: u64,
    /// With --analyze: large messages the publisher sent on BENCH_LARGE.
    #[arg(long, default_value_t = 40)]
    expect_large: u64,
}

const LARGE: usize = 1 << 20;
const URL: &str = "udpm://239.255.76.67:7667?ttl=0";

pub fn run(args: BenchBusArgs) -> anyhow::Result<()> {
    if !args.analyze.is_empty() {
        return analyze(&args);
    }
    let (memq, udpm) = match args.provider.as_str() {
        "all" => (true, true),
        "memq" => (true, false),
        "udpm" => (false, true),
        p => bail!("--provider must be memq, udpm or all, not `{p}`"),
    };
    println!("{}", Row::header());
    if memq {
        let bus = Lcm::new("memq://")?;
        bench_provider("memq", &bus, &bus, &args)?;
    }
    if udpm {
        #[cfg(target_os = "linux")]
        {
            use fluentpick_lcm::netns::NetNs;
            if let Some(why) = NetNs::unavailable_reason() {
                bail!("udpm needs a private network namespace: {why} (use --provider memq)");
            }
            let ns = NetNs::create("bench").context("creating a network namespace")?;
            let (tx, rx) =
                ns.run(|| Ok::<_, anyhow::Error>((Lcm::new(URL)?, Lcm::new(URL)?)))??;
            bench_provider("udpm", &tx, &rx, &args)?;
            let s = rx.stats();
            println!(
                "udpm receiver: receive buffer {} bytes; dropped {} kernel, {} queue full, {} incomplete",
                s.recv_buf_bytes, s.dropped_kernel, s.dropped_queue_full, s.dropped_incomplete
            );
        }
        #[cfg(not(target_os = "linux"))]
        bail!("udpm benchmark needs Linux network namespaces");
    }
    Ok(())
}

fn bench_provider(name: &str, tx: &Lcm, rx: &Lcm, a: &BenchBusArgs) -> anyhow::Result<()> {
    let runs = [
        ("200 B paced", a.small, a.small_size, Some(a.rate)),
        ("200 B burst", a.small, a.small_size, None),
        ("1 MiB paced", a.large, LARGE, Some(a.large_rate)),
        ("1 MiB burst", a.large, LARGE, None),
    ];
    for (i, (label, n, size, rate)) in runs.into_iter().enumerate() {
        let label = label.replace("200 B", &format!("{size} B"));
        let channel = format!("BENCH_{i}");
        let row = measure(tx, rx, &channel, n, size, rate)?;
        println!("{}", row.format(name, &label));
    }
    Ok(())
}

struct Row {
    sent: usize,
    received: usize,
    secs: f64,
    bytes: usize,
    lat_us: Vec<f64>,
}

impl Row {
    fn header() -> String {
        format!(
            "{:<6} {:<13} {:>7} {:>8} {:>6} {:>11} {:>9} {:>8} {:>8}",
            "bus", "run", "sent", "received", "lost", "msgs/s", "MB/s", "p50 µs", "p99 µs"
        )
    }

    fn format(&self, bus: &str, run: &str) -> String {
        format!(
            "{:<6} {:<13} {:>7} {:>8} {:>6} {:>11.0} {:>9.1} {:>8.1} {:>8.1}",
            bus,
            run,
            self.sent,
            self.received,
            self.sent - self.received,
            self.received as f64 / self.secs,
            self.bytes as f64 / self.secs / 1e6,
            percentile(&self.lat_us, 0.50),
            percentile(&self.lat_us, 0.99),
        )
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Publishes `n` messages of `size` bytes (paced at `rate` Hz, or as fast as possible) while a
/// thread receives them; latency is publish call to `recv` return.
fn measure(
    tx: &Lcm,
    rx: &Lcm,
    channel: &str,
    n: usize,
    size: usize,
    rate: Option<f64>,
) -> anyhow::Result<Row> {
    let sub = rx.subscribe_with_capacity(channel, n.max(1))?;
    let base = Instant::now();
    let receiver = std::thread::scope(|s| -> anyhow::Result<Row> {
        let h = s.spawn(|| {
            let mut seen = vec![false; n];
            let mut lat = Vec::with_capacity(n);
            let (mut first, mut last) = (None, base);
            let mut received = 0;
            while received < n {
                let Some(m) = sub.recv_timeout(Duration::from_secs(2)) else {
                    break;
                };
                let now = Instant::now();
                let seq = u64::from_be_bytes(m.data[0..8].try_into().unwrap()) as usize;
                let sent_ns = u64::from_be_bytes(m.data[16..24].try_into().unwrap());
                if seq < n && !seen[seq] {
                    seen[seq] = true;
                    received += 1;
                    lat.push((now - base).as_nanos().saturating_sub(sent_ns as u128) as f64 / 1e3);
                    first.get_or_insert(now);
                    last = now;
                }
            }
            (received, lat, first, last)
        });
        let mut buf = vec![0u8; size.max(24)];
        let start = Instant::now();
        for i in 0..n {
            if let Some(r) = rate {
                let due = start + Duration::from_secs_f64(i as f64 / r);
                loop {
                    let now = Instant::now();
                    if now >= due {
                        break;
                    }
                    if due - now > Duration::from_micros(200) {
                        std::thread::sleep(due - now - Duration::from_micros(100));
                    } else {
                        std::hint::spin_loop();
                    }
                }
            }
            buf[0..8].copy_from_slice(&(i as u64).to_be_bytes());
            buf[8..16].copy_from_slice(&fluentpick_lcm::now_utime().to_be_bytes());
            buf[16..24].copy_from_slice(&(base.elapsed().as_nanos() as u64).to_be_bytes());
            tx.publish_raw(channel, &buf)?;
        }
        let send_secs = start.elapsed().as_secs_f64();
        let (received, mut lat, first, last) = h.join().expect("receiver thread");
        lat.sort_by(f64::total_cmp);
        let secs = match first {
            Some(_) => (last - start).as_secs_f64().max(send_secs).max(1e-9),
            None => send_secs.max(1e-9),
        };
        Ok(Row {
            sent: n,
            received,
            secs,
            bytes: received * size,
            lat_us: lat,
        })
    })?;
    Ok(receiver)
}

/// Loss and latency (log timestamp minus the publisher's send time) in recorded logs.
fn analyze(a: &BenchBusArgs) -> anyhow::Result<()> {
    println!(
        "{:<40} {:>12} {:>6} {:>8} {:>8} {:>12} {:>6} {:>8} {:>8}",
        "log", "small recvd", "lost", "p50 µs", "p99 µs", "large recvd", "lost", "p50 µs", "p99 µs"
    );
    for path in &a.analyze {
        let mut r = LogReader::open(path).with_context(|| format!("opening {}", path.display()))?;
        let mut stats = [
            (std::collections::HashSet::new(), Vec::new()),
            (Default::default(), Vec::new()),
        ];
        while let Some(e) = r.next_event()? {
            let k = match e.channel.as_str() {
                "BENCH_SMALL" => 0,
                "BENCH_LARGE" => 1,
                _ => continue,
            };
            if e.data.len() < 16 {
                continue;
            }
            let seq = u64::from_be_bytes(e.data[0..8].try_into().unwrap());
            let sent = i64::from_be_bytes(e.data[8..16].try_into().unwrap());
            if stats[k].0.insert(seq) {
                stats[k].1.push((e.timestamp - sent) as f64);
            }
        }
        for s in &mut stats {
            s.1.sort_by(f64::total_cmp);
        }
        let [(small, ls), (large, ll)] = &stats;
        println!(
            "{:<40} {:>12} {:>6} {:>8.0} {:>8.0} {:>12} {:>6} {:>8.0} {:>8.0}",
            path.display().to_string(),
            small.len(),
            a.expect_small as i64 - small.len() as i64,
            percentile(ls, 0.5),
            percentile(ls, 0.99),
            large.len(),
            a.expect_large as i64 - large.len() as i64,
            percentile(ll, 0.5),
            percentile(ll, 0.99),
        );
        if !r.damage().is_empty() {
            println!(
                "  ({} damaged stretches in {})",
                r.damage().len(),
                path.display()
            );
        }
    }
    Ok(())
}
