//! Throughput of the simulator and the shim in simulated time, and the live loop's jitter.
//!
//! `cargo run --release -p fluentpick-shim --example bench_shim [-- --live-seconds 10]`
//!
//! Prints: simulated seconds per wall second for (1) the world alone, (2) ShimCore + world,
//! (3) the whole ShimNode over memq with a 100 Hz commander and a subscriber draining every
//! message (what lockstep runs), and (4) the live 1 kHz loop's lateness p50/p99/max.
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use fluentpick_lcm::Lcm;
use fluentpick_msgs::fluentpick as msg;
#[path = "../tests/support/mod.rs"]
mod support;

use fluentpick_node::run_live;
use fluentpick_shim::{Inputs, RobotBackend, ShimConfig, ShimCore};
use fluentpick_sim::{Actuation, Scenario, SimBackend, World};
use glam::DVec3;
use support::sim_node;

const SIM_S: f64 = 20.0;

fn attractor(t: f64) -> DVec3 {
    // A slow figure in front of the robot, away from the bottle.
    DVec3::new(
        0.45 + 0.05 * (t * 1.3).sin(),
        0.1 * (t * 0.7).sin(),
        0.30 + 0.03 * (t * 2.1).cos(),
    )
}

fn command(t: f64) -> msg::FrankaCommand {
    msg::FrankaCommand {
        utime: (t * 1e6) as i64,
        state_utime: 0,
        kind: 0,
        deadman: true,
        attractor_position: attractor(t).to_array(),
        attractor_orientation: [0.0, 1.0, 0.0, 0.0],
        stiffness_translational: [800.0; 3],
        stiffness_rotational: [30.0; 3],
    }
}

fn report(name: &str, wall: Duration, steps: u64) {
    let w = wall.as_secs_f64();
    println!(
        "{name:<34} {:>10.0} steps/s  {:>7.1}x real time  ({:.2} us/step)",
        steps as f64 / w,
        steps as f64 * 1e-3 / w,
        w * 1e6 / steps as f64
    );
}

fn main() {
    let live_s: f64 = std::env::args()
        .skip_while(|a| a != "--live-seconds")
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0);
    let scenario = Scenario::grocery();
    let n = (SIM_S * 1000.0) as u64;

    // (1) the world alone
    let mut w = World::new(&scenario);
    let t0 = Instant::now();
    for i in 0..n {
        let t = i as f64 * 1e-3;
        let a = Actuation {
            attractor_position: attractor(t),
            attractor_orientation: glam::DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0),
            stiffness_translational: DVec3::splat(800.0),
            stiffness_rotational: DVec3::splat(30.0),
        };
        w.step(1e-3, &a);
    }
    report("world alone", t0.elapsed(), n);

    // (2) ShimCore (Ruckig + envelope) + world
    let cfg = ShimConfig::default();
    let mut b = SimBackend::new(&scenario);
    let mut core = ShimCore::new(&cfg, &b.read_state(0).unwrap());
    let t0 = Instant::now();
    for i in 0..n {
        let now = i as i64 * 1000;
        let m = b.read_state(0).unwrap();
        let c = (i % 10 == 0).then(|| command(i as f64 * 1e-3));
        let out = core.step(
            now,
            Inputs {
                measured: &m,
                commands: c.as_slice(),
                gripper_commands: &[],
                fault: None,
            },
        );
        b.apply(&out.setpoint).unwrap();
        b.advance(0, 1e-3).unwrap();
    }
    report("shim core + world", t0.elapsed(), n);

    // (3) the node over memq, as lockstep steps it
    let lcm = Lcm::new("memq://").unwrap();
    let all = lcm.subscribe_with_capacity(".*", 1 << 16).unwrap();
    let mut node = sim_node(&cfg, &scenario, &lcm);
    let t0 = Instant::now();
    let mut delivered = 0u64;
    for i in 0..n {
        let now = i as i64 * 1000;
        if i % 10 == 0 {
            let m = command(i as f64 * 1e-3);
            lcm.publish("FRANKA_COMMAND", &m).unwrap();
        }
        node.step(now).unwrap();
        while all.try_recv().is_some() {
            delivered += 1;
        }
    }
    report("shim node over memq (lockstep)", t0.elapsed(), n);
    println!("{:<34} {delivered} messages delivered", "");

    // (4) live: 1 kHz on wall time
    let lcm = Lcm::new("memq://").unwrap();
    let mut node = sim_node(&cfg, &scenario, &lcm);
    let stop = AtomicBool::new(false);
    let s = run_live(
        &mut [&mut node],
        &stop,
        Some(Duration::from_secs_f64(live_s)),
    )
    .unwrap()
    .remove(0);
    println!(
        "live 1 kHz for {live_s} s: {} cycles, lateness p50 {:.1} us, p99 {:.1} us, max {:.1} us, {} overruns",
        s.steps, s.lateness_p50_us, s.lateness_p99_us, s.lateness_max_us, s.overruns
    );
}
