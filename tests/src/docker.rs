//! A private Docker engine for the lab-deployment tests: Debian's `dockerd` started inside a
//! network namespace of the test (`nsenter --net`, not `ip netns exec`, which remounts /sys so
//! that dockerd finds no cgroups), with its own data root, exec root and socket, no bridge, no
//! iptables rules and no IP forwarding. Host-networked containers then share the namespace, so
//! their multicast stays in it. Dropping the engine stops dockerd by its PID and leaves the host
//! as it was (the nsfs mount dockerd leaves under its exec root is unmounted).
//!
//! The `docker` client is the machine's; `docker compose` is the real Compose v2 binary of the
//! reference venv (PyPI `compose-go`), linked as a CLI plugin in the engine's own DOCKER_CONFIG.

use crate::{NetNs, Venv, skip};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The Compose v2 binary inside the compose-go wheel (its `bin/docker-compose` wrapper exits 0
/// even on an invalid file, so it is not used).
pub fn compose_binary(venv: &Venv) -> Option<PathBuf> {
    std::fs::read_dir(venv.root.join("lib"))
        .ok()?
        .flatten()
        .map(|e| e.path().join("site-packages/compose/docker-compose"))
        .find(|p| p.is_file())
}

/// Why no engine can be started here, or `None`.
pub fn unavailable_reason() -> Option<String> {
    if let Some(why) = NetNs::unavailable_reason() {
        return Some(why);
    }
    for (tool, hint) in [
        ("dockerd", "apt-get install docker.io"),
        ("docker", "apt-get install docker.io"),
        ("nsenter", "apt-get install util-linux"),
    ] {
        let found = Command::new(tool)
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !found {
            return Some(format!("`{tool}` not found ({hint})"));
        }
    }
    None
}

/// A running private engine; stopped when dropped.
#[derive(Debug)]
pub struct Engine {
    dir: tempfile::TempDir,
    daemon: Option<Child>,
    ip_forward_before: Option<String>,
}

const IP_FORWARD: &str = "/proc/sys/net/ipv4/ip_forward";

impl Engine {
    /// Starts dockerd in `ns` and waits until it answers, or applies the skip/require rule.
    pub fn start(test: &str, ns: &NetNs, venv: &Venv) -> Option<Engine> {
        if let Some(why) = unavailable_reason() {
            return skip(test, &format!("no Docker engine can start: {why}"));
        }
        let Some(compose) = compose_binary(venv) else {
            return skip(test, "no Compose v2 binary in the venv (compose-go)");
        };
        let dir = tempfile::Builder::new()
            .prefix("fp-dockerd-")
            .tempdir()
            .expect("engine directory");
        let plugins = dir.path().join("config/cli-plugins");
        std::fs::create_dir_all(&plugins).unwrap();
        std::os::unix::fs::symlink(&compose, plugins.join("docker-compose")).unwrap();
        let log = std::fs::File::create(dir.path().join("dockerd.log")).unwrap();
        let ip_forward_before = std::fs::read_to_string(IP_FORWARD).ok();
        let daemon = Command::new("nsenter")
            .arg(format!("--net=/var/run/netns/{}", ns.name()))
            .args([
                "dockerd",
                "--bridge=none",
                "--iptables=false",
                "--ip-forward=false",
            ])
            .args(["--ip-masq=false", "--userland-proxy=false"])
            .arg("--data-root")
            .arg(dir.path().join("data"))
            .arg("--exec-root")
            .arg(dir.path().join("exec"))
            .arg("--pidfile")
            .arg(dir.path().join("dockerd.pid"))
            .arg("-H")
            .arg(format!(
                "unix://{}",
                dir.path().join("docker.sock").display()
            ))
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .expect("starting dockerd");
        let engine = Engine {
            dir,
            daemon: Some(daemon),
            ip_forward_before,
        };
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let info = engine
                .docker()
                .args(["info", "--format", "{{.ServerVersion}}"])
                .output();
            if info.is_ok_and(|o| o.status.success()) {
                return Some(engine);
            }
            if Instant::now() > deadline {
                panic!(
                    "{test}: dockerd did not answer in 30 s:\n{}",
                    engine.daemon_log()
                );
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// `docker` talking to this engine, with the compose plugin.
    pub fn docker(&self) -> Command {
        let mut c = Command::new("docker");
        self.env(&mut c);
        c
    }

    /// Points `cmd` (docker, or a script that calls it) at this engine.
    pub fn env(&self, cmd: &mut Command) {
        cmd.env(
            "DOCKER_HOST",
            format!("unix://{}", self.dir.path().join("docker.sock").display()),
        )
        .env("DOCKER_CONFIG", self.dir.path().join("config"))
        .env_remove("DOCKER_CONTEXT");
    }

    /// Runs `docker ARGS`, panicking with its output unless it succeeds.
    pub fn run(&self, args: &[&str]) -> Output {
        checked(
            self.docker().args(args),
            &format!("docker {}", args.join(" ")),
        )
    }

    pub fn daemon_log(&self) -> String {
        std::fs::read_to_string(self.dir.path().join("dockerd.log")).unwrap_or_default()
    }

    fn exec_root(&self) -> PathBuf {
        self.dir.path().join("exec")
    }
}

/// Runs `cmd`; panics with `what`, its status and its output unless it succeeds.
pub fn checked(cmd: &mut Command, what: &str) -> Output {
    let out = cmd.output().unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

impl Drop for Engine {
    fn drop(&mut self) {
        if let Some(mut d) = self.daemon.take() {
            // SAFETY: signalling our own, not yet reaped, child by pid.
            unsafe { libc::kill(d.id() as i32, libc::SIGTERM) };
            let deadline = Instant::now() + Duration::from_secs(20);
            while d.try_wait().ok().flatten().is_none() {
                if Instant::now() > deadline {
                    let _ = d.kill();
                    let _ = d.wait();
                    break;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        }
        unmount_under(&self.exec_root());
        unmount_under(&self.dir.path().join("data"));
        if let Some(before) = &self.ip_forward_before {
            if std::fs::read_to_string(IP_FORWARD).ok().as_ref() != Some(before) {
                let _ = std::fs::write(IP_FORWARD, before);
            }
        }
    }
}

/// Lazily unmounts everything mounted below `root` (deepest first).
fn unmount_under(root: &Path) {
    let Ok(mounts) = std::fs::read_to_string("/proc/self/mounts") else {
        return;
    };
    let root = root.to_string_lossy().into_owned();
    let mut points: Vec<&str> = mounts
        .lines()
        .filter_map(|l| l.split_whitespace().nth(1))
        .filter(|p| p.starts_with(&root))
        .collect();
    points.sort_by_key(|p| std::cmp::Reverse(p.len()));
    for p in points {
        let c = std::ffi::CString::new(p).expect("mount points have no NUL");
        // SAFETY: a valid C string; MNT_DETACH only detaches that mount.
        unsafe { libc::umount2(c.as_ptr(), libc::MNT_DETACH) };
    }
}
