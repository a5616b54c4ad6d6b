//! The simulator behind the robot contract: what it reports is on the clock that steps it.

use fluentpick_sim::{DelayDistribution, GripperCommand, RobotBackend, Scenario, SimBackend};

/// Live, the shim steps the backend on epoch µs: the gripper's command and motion-start times
/// come back on that time base (a scheduler measures the delay as their difference), not on
/// the time since the simulator started.
#[test]
fn gripper_times_are_on_the_clock_that_steps_the_backend() {
    let mut scenario = Scenario::grocery();
    scenario.gripper_delay = DelayDistribution::Fixed { delay_s: 0.25 };
    let mut sim = SimBackend::new(&scenario);
    let epoch_us: i64 = 1_797_482_255_420_123;
    let mut now = epoch_us;
    let step = |sim: &mut SimBackend, now: &mut i64| {
        sim.read_state(*now).unwrap();
        sim.advance(*now, 0.001).unwrap();
        *now += 1000;
    };
    for _ in 0..10 {
        step(&mut sim, &mut now);
    }
    let sent_at = now;
    sim.read_state(now).unwrap();
    sim.gripper_command(1, &GripperCommand::grasp(0.0, 0.1, 5.0))
        .unwrap();
    sim.advance(now, 0.001).unwrap();
    now += 1000;
    for _ in 0..400 {
        step(&mut sim, &mut now);
    }
    let g = sim.gripper_state().unwrap();
    assert_eq!(g.last_command_utime, sent_at);
    let delay_us = g.motion_start_utime - g.last_command_utime;
    assert!(
        (249_000..=251_000).contains(&delay_us),
        "measured delay {delay_us} µs, scenario 0.25 s"
    );
}
