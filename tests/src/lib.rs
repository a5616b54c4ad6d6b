//! Shared helpers for the cross-component tests: finding the reference tools, the skip/require
//! rule, and private network namespaces for multicast traffic.
//!
//! Rule: a test that needs something missing here (the reference virtual environment, root,
//! `ip`) prints a clear `skipped: ...` line and returns, unless `FLUENTPICK_REQUIRE_REFERENCE=1`,
//! in which case it fails.

use std::path::{Path, PathBuf};

pub mod docker;
pub mod fuzz;

pub use fluentpick_lcm::netns::NetNs;

/// The workspace root (parent of this crate).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// Whether missing prerequisites must fail tests instead of skipping them.
pub fn reference_required() -> bool {
    std::env::var("FLUENTPICK_REQUIRE_REFERENCE").is_ok_and(|v| v == "1")
}

/// Skips (prints and returns `None`) or, when references are required, panics.
pub fn skip<T>(test: &str, why: &str) -> Option<T> {
    if reference_required() {
        panic!("{test}: {why} (FLUENTPICK_REQUIRE_REFERENCE=1)");
    }
    eprintln!("skipped: {test}: {why}");
    None
}

/// The reference Python environment: `$FLUENTPICK_VENV` or `<workspace>/.venv`.
#[derive(Debug, Clone)]
pub struct Venv {
    pub root: PathBuf,
}

impl Venv {
    /// Finds the environment, or applies the skip/require rule.
    pub fn find(test: &str) -> Option<Venv> {
        let root = std::env::var_os("FLUENTPICK_VENV")
            .map(PathBuf::from)
            .unwrap_or_else(|| workspace_root().join(".venv"));
        let v = Venv { root };
        if v.python().is_file() && v.bin("lcm-logger").is_file() {
            Some(v)
        } else {
            skip(
                test,
                &format!(
                    "reference tools missing at {}, run scripts/venv.sh",
                    v.root.display()
                ),
            )
        }
    }

    pub fn python(&self) -> PathBuf {
        self.bin("python")
    }

    pub fn bin(&self, name: &str) -> PathBuf {
        self.root.join("bin").join(name)
    }

    /// The native reference tool (`lcm-logger`, `lcm-logplayer`, ...) from the wheel's `bin/`,
    /// not the Python launcher in the environment's `bin/` (which runs it as a child process,
    /// so signals would reach only the launcher).
    pub fn tool(&self, name: &str) -> PathBuf {
        self.site_packages()
            .map(|s| s.join("bin").join(name))
            .filter(|p| p.is_file())
            .unwrap_or_else(|| self.bin(name))
    }

    fn site_packages(&self) -> Option<PathBuf> {
        std::fs::read_dir(self.root.join("lib"))
            .ok()?
            .flatten()
            .find_map(|e| {
                let site = e.path().join("site-packages");
                site.join("lcm").is_dir().then_some(site)
            })
    }

    /// `liblcm.so` and the C headers shipped in the lcm wheel: (include dir, lib dir).
    pub fn lcm_c_sdk(&self) -> Option<(PathBuf, PathBuf)> {
        let site = self.site_packages()?;
        site.join("lib/liblcm.so")
            .is_file()
            .then(|| (site.join("include"), site.join("lib")))
    }
}

/// A fresh network namespace with a multicast route, or the skip/require rule when this
/// process cannot make one (not root, no `ip`).
pub fn netns(test: &str, tag: &str) -> Option<NetNs> {
    if let Some(why) = NetNs::unavailable_reason() {
        return skip(test, &format!("cannot create a network namespace: {why}"));
    }
    match NetNs::create(tag) {
        Ok(ns) => Some(ns),
        Err(e) => skip(test, &format!("cannot create a network namespace: {e}")),
    }
}

/// Deterministic test payload: `len` bytes derived from `seed`.
pub fn payload(seed: u64, len: usize) -> Vec<u8> {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect()
}

/// Runs a Python snippet with the reference environment; panics with its stderr on failure.
pub fn run_python(venv: &Venv, ns: Option<&NetNs>, script: &str, args: &[&str]) -> String {
    let mut cmd = match ns {
        Some(ns) => ns.command(venv.python()),
        None => std::process::Command::new(venv.python()),
    };
    let out = cmd
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("running python");
    assert!(
        out.status.success(),
        "python failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// Owns a child process (a reference tool): interrupt it explicitly, or it is killed when the
/// guard drops, so a failing test leaves nothing running inside a deleted namespace.
#[derive(Debug)]
pub struct ChildGuard(Option<std::process::Child>);

impl ChildGuard {
    pub fn new(child: std::process::Child) -> Self {
        ChildGuard(Some(child))
    }

    pub fn id(&self) -> u32 {
        self.0.as_ref().map(|c| c.id()).unwrap_or(0)
    }

    /// The child's piped stdout, to read from while it runs ([`ChildGuard::wait`] gets the rest).
    pub fn stdout(&mut self) -> Option<&mut std::process::ChildStdout> {
        self.0.as_mut()?.stdout.as_mut()
    }

    /// Its exit status if it has exited, without waiting.
    pub fn try_wait(&mut self) -> Option<std::process::ExitStatus> {
        self.0.as_mut()?.try_wait().ok().flatten()
    }

    /// Sends SIGINT (tools flush and exit on it) and waits.
    pub fn interrupt_and_wait(mut self) -> std::process::ExitStatus {
        let mut c = self.0.take().expect("child present");
        // SAFETY: signalling our own, not yet reaped, child by pid.
        unsafe { libc::kill(c.id() as i32, libc::SIGINT) };
        c.wait().expect("waiting for child")
    }

    /// Waits for it to exit by itself.
    pub fn wait(mut self) -> std::process::Output {
        self.0
            .take()
            .expect("child present")
            .wait_with_output()
            .expect("waiting for child")
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
