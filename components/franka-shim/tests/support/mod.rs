//! What the shim's tests share: the simulator behind the shim's node, and a Franka double.
#![allow(dead_code)]

pub mod fake_franka;

use fluentpick_lcm::Lcm;
use fluentpick_shim::ShimConfig;
use fluentpick_shim::node::ShimNode;
use fluentpick_sim::{Scenario, SimBackend};
pub use fluentpick_system::sim_channels;

/// The shim's node on the simulator with `scenario`, on `lcm`.
pub fn sim_node(cfg: &ShimConfig, scenario: &Scenario, lcm: &Lcm) -> ShimNode {
    let backend = SimBackend::on_bus(scenario, lcm, sim_channels(cfg)).unwrap();
    ShimNode::new(cfg, Box::new(backend), lcm).unwrap()
}
