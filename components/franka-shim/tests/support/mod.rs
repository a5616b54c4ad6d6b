//! What the shim's tests share: the simulator behind the shim's node, and a Franka double.
#![allow(dead_code)]

pub mod fake_franka;

use fluentpick_lcm::Lcm;
use fluentpick_shim::ShimConfig;
use fluentpick_shim::node::ShimNode;
use fluentpick_sim::{Scenario, SimBackend, SimChannels};

/// The simulator's channels and rates as the shim's configuration gives them.
pub fn sim_channels(cfg: &ShimConfig) -> SimChannels {
    SimChannels {
        world: cfg.channels.sim_world.clone(),
        hand: cfg.channels.sim_hand.clone(),
        reset: cfg.channels.sim_reset.clone(),
        object_frame: cfg.channels.object_frame.clone(),
        goal_frame: cfg.channels.goal_frame.clone(),
        world_hz: cfg.rates.sim_world_hz,
        object_frame_hz: cfg.rates.object_frame_hz,
        goal_frame_hz: cfg.rates.goal_frame_hz,
    }
}

/// The shim's node on the simulator with `scenario`, on `lcm`.
pub fn sim_node(cfg: &ShimConfig, scenario: &Scenario, lcm: &Lcm) -> ShimNode {
    let backend = SimBackend::on_bus(scenario, lcm, sim_channels(cfg)).unwrap();
    ShimNode::new(cfg, Box::new(backend), lcm).unwrap()
}
