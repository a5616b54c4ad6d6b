//! Same measurement as `fluentpick bench policy`, runnable without the full binary:
//! `cargo run --release -p fluentpick-policy --example bench_policy -- [N ...] [--no-fit]`.
//! Prints one JSON line per N: {"points", "step_ns", "fit_ms", "lml", "evaluations"}.

use fluentpick_policy::bench_data;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let no_fit = args.iter().any(|a| a == "--no-fit");
    let mut sizes: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    if sizes.is_empty() {
        sizes = vec![110, 300, 1000, 2000];
    }
    for n in sizes {
        let m = bench_data::measure(n, !no_fit).expect("benchmark runs");
        println!(
            "{{\"points\": {n}, \"step_ns\": {:.0}, \"fit_ms\": {}, \"lml\": {}, \"evaluations\": {}}}",
            m.step_ns,
            m.fit_ms.map_or("null".into(), |v| format!("{v:.2}")),
            m.lml.map_or("null".into(), |v| format!("{v}")),
            m.evaluations.map_or("null".into(), |v| format!("{v}"))
        );
    }
}
