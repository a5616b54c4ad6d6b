//! Replays the fuzz corpus (fuzz/corpus/<target>/*, the inputs libFuzzer found and the seeds
//! they started from) through the fuzz targets' bodies on the stable toolchain: no input may
//! panic. Each target also meets a few hundred inputs derived from its corpus here, so a
//! fresh checkout without a long fuzz run still exercises every decoder.

use fluentpick_tests::fuzz::TARGETS;
use fluentpick_tests::workspace_root;

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = workspace_root().join("fuzz/corpus").join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .collect();
    files.sort();
    files.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

#[test]
fn every_target_has_a_corpus_and_no_input_of_it_panics() {
    for (name, body) in TARGETS {
        let inputs = corpus(name);
        assert!(!inputs.is_empty(), "{name}: empty corpus");
        for input in &inputs {
            body(input);
        }
    }
}

#[test]
fn mutated_corpus_inputs_do_not_panic_either() {
    // A deterministic mutator: truncations, bit flips and splices of the corpus.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    for (name, body) in TARGETS {
        let inputs = corpus(name);
        for _ in 0..300 {
            let a = &inputs[next() as usize % inputs.len()];
            let b = &inputs[next() as usize % inputs.len()];
            let mut m = a.clone();
            match next() % 3 {
                0 => m.truncate(next() as usize % (m.len() + 1)),
                1 => {
                    for _ in 0..1 + next() % 8 {
                        if !m.is_empty() {
                            let i = next() as usize % m.len();
                            m[i] ^= 1 << (next() % 8);
                        }
                    }
                }
                _ => {
                    let cut = next() as usize % (m.len() + 1);
                    m.truncate(cut);
                    m.extend_from_slice(&b[next() as usize % (b.len() + 1)..]);
                }
            }
            body(&m);
        }
        eprintln!("{name}: {} corpus inputs, 300 mutations", inputs.len());
    }
}
