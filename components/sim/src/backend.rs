//! The simulator as a robot: the [`RobotBackend`] the shim drives, and what only the simulator
//! has on the bus, which it owns itself: it publishes the world (SIM_WORLD) and, standing in for
//! a camera on the table, the tracked pose of the object to pick (OBJECT_FRAME) and the goal
//! region's marker (GOAL_FRAME, where the scenario puts the goal), and it takes
//! the simulated person's hand (SIM_HAND) and the putting back of objects (SIM_RESET).

use crate::object::ObjectState;
use crate::scenario::{Scenario, quat_wxyz};
use crate::world::{HandSpring, HandTwist, World, WorldSnapshot};
use fluentpick_lcm::{Lcm, LcmError, Schedule, TypedSubscription, literal_channel};
use fluentpick_msgs::fluentpick as msg;
use fluentpick_node::Ports;
use fluentpick_robot::{
    Actuation, BackendError, EeState, GripperCommand, GripperStatus, RobotBackend,
};
use glam::DVec3;

/// The simulator's channels and rates (the shim's `[channels]` and `[rates]` for its backend).
#[derive(Debug, Clone, PartialEq)]
pub struct SimChannels {
    pub world: String,
    pub hand: String,
    pub reset: String,
    pub object_frame: String,
    pub goal_frame: String,
    pub world_hz: f64,
    /// 0: no object tracking.
    pub object_frame_hz: f64,
    /// 0: no goal marker.
    pub goal_frame_hz: f64,
}

/// The simulator as a robot, with its own traffic on the bus.
#[derive(Debug)]
pub struct SimBackend {
    world: World,
    setpoint: Actuation,
    bus: Option<SimBus>,
}

#[derive(Debug)]
struct SimBus {
    lcm: Lcm,
    channels: SimChannels,
    hands: TypedSubscription<msg::SimHand>,
    resets: TypedSubscription<msg::SimReset>,
    last_reset: Option<i32>,
    world_schedule: Schedule,
    object_frame_schedule: Option<Schedule>,
    goal_frame_schedule: Option<Schedule>,
}

impl SimBackend {
    /// The world of `scenario`, off the bus (only the robot contract).
    pub fn new(scenario: &Scenario) -> Self {
        let world = World::new(scenario);
        let e = *world.ee();
        SimBackend {
            setpoint: Actuation::compliant(e.position, e.orientation),
            world,
            bus: None,
        }
    }

    /// The world of `scenario` with its channels on `lcm`.
    pub fn on_bus(scenario: &Scenario, lcm: &Lcm, channels: SimChannels) -> Result<Self, LcmError> {
        let mut backend = Self::new(scenario);
        backend.bus = Some(SimBus {
            hands: lcm.subscribe_typed(&literal_channel(&channels.hand))?,
            resets: lcm.subscribe_typed(&literal_channel(&channels.reset))?,
            lcm: lcm.clone(),
            last_reset: None,
            world_schedule: Schedule::new(channels.world_hz),
            object_frame_schedule: (channels.object_frame_hz > 0.0)
                .then(|| Schedule::new(channels.object_frame_hz)),
            goal_frame_schedule: (channels.goal_frame_hz > 0.0)
                .then(|| Schedule::new(channels.goal_frame_hz)),
            channels,
        });
        Ok(backend)
    }

    pub fn world_ref(&self) -> &World {
        &self.world
    }
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The person's hand and the resets that arrived: they act from this cycle on.
    fn take_inputs(&mut self) {
        let Some(bus) = self.bus.as_mut() else {
            return;
        };
        let (mass, inertia) = {
            let r = &self.world.scenario().robot;
            (r.mass, r.inertia)
        };
        while let Some((_, h)) = bus.hands.try_recv() {
            let target = DVec3::from_array(h.target_position);
            let twist = HandTwist::new(
                quat_wxyz(h.target_orientation),
                h.rotational_stiffness,
                h.max_torque,
                inertia,
            );
            let spring = (h.active && target.is_finite())
                .then(|| HandSpring::new(target, h.stiffness, h.max_force, mass).with_twist(twist));
            self.world.set_hand_spring(spring);
        }
        while let Some((_, r)) = bus.resets.try_recv() {
            // A reset is repeated until seen; its sequence number tells a new one.
            if bus.last_reset != Some(r.sequence) {
                bus.last_reset = Some(r.sequence);
                self.world.reset_objects();
            }
        }
    }

    /// SIM_WORLD, OBJECT_FRAME and GOAL_FRAME when due, from one snapshot of the world.
    fn publish_world(&mut self, now_us: i64) -> Result<(), LcmError> {
        let Some(bus) = self.bus.as_mut() else {
            return Ok(());
        };
        let world_due = bus.world_schedule.due(now_us);
        let tracking_due = bus
            .object_frame_schedule
            .as_mut()
            .is_some_and(|s| s.due(now_us));
        let goal_due = bus
            .goal_frame_schedule
            .as_mut()
            .is_some_and(|s| s.due(now_us));
        if !(world_due || tracking_due || goal_due) {
            return Ok(());
        }
        let w = self.world.snapshot();
        let tracked = tracking_due.then(|| tracked_object(now_us, &w));
        if goal_due {
            // A marker on the goal region: the frame the goal policy is taught in.
            let m = msg::NamedPose {
                utime: now_us,
                name: "goal".into(),
                valid: true,
                position: w.goal_position,
                orientation: [1.0, 0.0, 0.0, 0.0],
            };
            bus.lcm.publish(&bus.channels.goal_frame, &m)?;
        }
        if world_due {
            let m = msg::SimWorld {
                utime: now_us,
                num_objects: w.names.len() as i32,
                names: w.names,
                positions: w.positions,
                orientations: w.orientations,
                states: w.states.iter().map(|s| s.code()).collect(),
                goal_position: w.goal_position,
                goal_half_extent: w.goal_half_extent,
                gripper_width: w.gripper_width,
            };
            bus.lcm.publish(&bus.channels.world, &m)?;
        }
        if let Some(m) = tracked {
            bus.lcm.publish(&bus.channels.object_frame, &m)?;
        }
        Ok(())
    }
}

/// What a camera tracking the object to pick (the scenario's first) reports: the centre of its
/// base, valid while it stands free on the table (upright, or pushed along). Held, fallen or
/// placed, it is no longer the thing to pick. Round objects: no yaw is reported.
fn tracked_object(now_us: i64, w: &WorldSnapshot) -> msg::NamedPose {
    let free = w
        .states
        .first()
        .is_some_and(|s| matches!(s, ObjectState::Upright | ObjectState::Pushed));
    msg::NamedPose {
        utime: now_us,
        name: w.names.first().cloned().unwrap_or_default(),
        valid: free,
        position: w.positions.first().copied().unwrap_or_default(),
        orientation: [1.0, 0.0, 0.0, 0.0],
    }
}

impl RobotBackend for SimBackend {
    fn read_state(&mut self, now_us: i64) -> Result<EeState, BackendError> {
        self.world.follow_clock(now_us);
        self.take_inputs();
        Ok(*self.world.ee())
    }
    fn apply(&mut self, setpoint: &Actuation) -> Result<(), BackendError> {
        self.setpoint = *setpoint;
        Ok(())
    }
    fn advance(&mut self, now_us: i64, dt_s: f64) -> Result<(), BackendError> {
        self.publish_world(now_us)?;
        self.world.step(dt_s, &self.setpoint);
        Ok(())
    }
    fn gripper_command(&mut self, sequence: i32, cmd: &GripperCommand) -> Result<(), BackendError> {
        self.world.gripper_command(sequence, *cmd);
        Ok(())
    }
    fn gripper_state(&mut self) -> Result<GripperStatus, BackendError> {
        Ok(self.world.gripper())
    }
    fn ports(&self) -> Ports {
        match &self.bus {
            None => Ports::default(),
            Some(b) => {
                let c = &b.channels;
                let mut outputs = vec![c.world.clone()];
                if b.object_frame_schedule.is_some() {
                    outputs.push(c.object_frame.clone());
                }
                if b.goal_frame_schedule.is_some() {
                    outputs.push(c.goal_frame.clone());
                }
                Ports::new([&c.hand, &c.reset], outputs)
            }
        }
    }
}
