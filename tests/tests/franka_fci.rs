//! The whole system on the franka backend, against the simulated FCI robot: policies taught on
//! the built-in simulator (live, as `fluentpick up` runs it) are executed on the simulated
//! Panda through franka-rs, and the arm takes the simulator's path at the simulator's pace.

use fluentpick_fci_sim::{SimGripper, SimGripperConfig, SimRobot, SimRobotConfig};
use fluentpick_lcm::Lcm;
use fluentpick_msgs::channels;
use fluentpick_msgs::fluentpick::FrankaState;
use fluentpick_replay::playback::REPLAYABLE;
use fluentpick_shim::config::{BackendKind, RealtimeMode};
use fluentpick_shim::franka::decompose;
use fluentpick_system::{Configs, System, Timing};
use glam::DVec3;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

mod live_session;
use live_session::{execute_saved, teach};

/// The measured end-effector path (bus time, position, mode), and the execute press.
struct Session {
    path: Vec<(i64, DVec3, i8)>,
    executed_at: i64,
}

/// Runs the nodes live over memq with `person` on the pad, recording FRANKA_STATE.
fn session(configs: &Configs, person: impl FnOnce(&Lcm) -> Result<i64, String> + Send) -> Session {
    let lcm = Lcm::new("memq://").unwrap();
    let states = lcm
        .subscribe_typed::<FrankaState>(channels::FRANKA_STATE.name)
        .unwrap();
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let (lcm, stop) = (&lcm, &stop);
        let recorder = s.spawn(move || {
            let mut path = Vec::new();
            while !stop.load(Ordering::Relaxed) {
                while let Some((_, m)) = states.recv_timeout(Duration::from_millis(20)) {
                    path.push((m.utime, DVec3::from_array(m.position), m.mode));
                }
            }
            path
        });
        let nodes = s.spawn(move || -> Result<(), String> {
            let mut sys =
                System::wire(&REPLAYABLE, configs, lcm, Timing::Live).map_err(|e| e.to_string())?;
            fluentpick_node::run_live(&mut sys.nodes(), stop, Some(Duration::from_secs(60)))
                .map_err(|e| e.to_string())?;
            Ok(())
        });
        let executed_at = person(lcm);
        stop.store(true, Ordering::Relaxed);
        nodes.join().unwrap().expect("the nodes ran until stopped");
        Session {
            executed_at: executed_at.expect("the person's script went through"),
            path: recorder.join().unwrap(),
        }
    })
}

/// Positions every 10 ms for `seconds` after the execute press.
fn execution(s: &Session, seconds: f64) -> Vec<DVec3> {
    let mut out = Vec::new();
    let mut i = 0;
    for k in 0..(seconds * 100.0) as i64 {
        let t = s.executed_at + k * 10_000;
        while i + 1 < s.path.len() && s.path[i + 1].0 <= t {
            i += 1;
        }
        out.push(s.path[i].1);
    }
    out
}

fn length(p: &[DVec3]) -> f64 {
    p.windows(2).map(|w| (w[1] - w[0]).length()).sum()
}

#[test]
fn a_taught_policy_executes_on_the_simulated_panda_as_on_the_simulator() {
    let robot = SimRobot::start(SimRobotConfig::default()).unwrap();
    let hand = SimGripper::start(SimGripperConfig::default()).unwrap();
    let (p, q) = decompose(&robot.ee_pose());
    let dir = tempfile::tempdir().unwrap();

    // Taught and executed on the simulator, from the pose the Panda stands in.
    let mut on_sim = Configs::default();
    on_sim.attractor.policy_dir = dir.path().join("policies");
    let mut scenario = fluentpick_sim::Scenario::grocery();
    scenario.objects.clear();
    scenario.robot.start_position = p.to_array();
    scenario.robot.start_orientation = [q.w, q.x, q.y, q.z];
    on_sim.scenario = Some(scenario);
    let sim = session(&on_sim, teach);

    // The same policies, saved, executed on the simulated Panda.
    let mut on_robot = on_sim.clone();
    on_robot.scenario = None;
    on_robot.attractor.load_on_start = true;
    on_robot.shim.backend = BackendKind::Franka;
    on_robot.shim.franka.address = robot.address();
    on_robot.shim.franka.gripper_address = hand.address();
    on_robot.shim.franka.realtime = RealtimeMode::Ignore;
    let panda = session(&on_robot, |lcm| execute_saved(lcm, 2.5));

    assert!(
        panda
            .path
            .iter()
            .all(|&(_, _, mode)| mode != FrankaState::MODE_FAULT),
        "no fault on the robot"
    );
    let (a, b) = (execution(&sim, 2.5), execution(&panda, 2.5));
    let (la, lb) = (length(&a), length(&b));
    let apart = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (*x - *y).length())
        .fold(0.0, f64::max);
    let end = (a[a.len() - 1] - b[b.len() - 1]).length();
    // The shape alone: how far each point of the Panda's path is from the simulator's path.
    let shape = b
        .iter()
        .map(|y| {
            a.iter()
                .map(|x| (*x - *y).length())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    // The pace: when each has covered 90 % of its path.
    let at_90 = |p: &[DVec3], l: f64| {
        let mut run = 0.0;
        p.windows(2)
            .position(|w| {
                run += (w[1] - w[0]).length();
                run >= 0.9 * l
            })
            .map_or(f64::NAN, |i| i as f64 * 0.01)
    };
    let (ta, tb) = (at_90(&a, la), at_90(&b, lb));
    eprintln!(
        "shape: at most {shape:.3} m off the simulator's path; 90 % of the path at {ta:.2} s (simulator) and {tb:.2} s (Panda)"
    );
    eprintln!(
        "execution: simulator {la:.3} m, Panda {lb:.3} m of path; at most {apart:.3} m apart, \
         {end:.3} m at the end"
    );
    assert!(la > 0.08, "the simulator executed the taught reach: {la} m");
    // The same path at nearly the same pace. The Panda's apparent mass (several kg, with the
    // joints' reflected inertia) under the same D = 2√K gets going later than the simulator's
    // 1 kg and overshoots the end by about a centimetre before the hold.
    assert!(
        shape < 0.015,
        "the Panda's path was {shape} m off the simulator's"
    );
    assert!((lb / la - 1.0).abs() < 0.25, "path lengths {la} and {lb} m");
    assert!(apart < 0.04, "the paths were {apart} m apart");
    assert!(end < 0.015, "they end {end} m apart");
    assert!(
        (tb - ta).abs() < 0.4,
        "90 % of the path at {ta} s and {tb} s"
    );
}
