//! Collects the kinesthetic demonstration: every tick's pose and taught gripper width, tagged with
//! the policy frame active at the time, then split into one demonstration per frame in that
//! frame's coordinates. Resampling to 10 Hz and the 5 mm start rule are the policy core's job.

use crate::frame::FramePose;
use glam::{DQuat, DVec3};

/// One recorded tick, in the robot base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedTick {
    pub utime: i64,
    pub position: DVec3,
    pub orientation: DQuat,
    pub gripper_width: f64,
    pub frame: String,
    pub frame_pose: FramePose,
    /// No ACTIVE_FRAME had been heard yet: the tick belongs to the first frame that is.
    pub provisional: bool,
}

/// The samples of one frame, in that frame's coordinates, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSegment {
    pub frame: String,
    pub frame_pose: FramePose,
    /// (seconds since the recording began, local position, local orientation, width)
    pub samples: Vec<(f64, DVec3, DQuat, f64)>,
}

#[derive(Debug, Clone, Default)]
pub struct DemoRecorder {
    ticks: Vec<RecordedTick>,
}

/// A recording is capped so a forgotten "stop" cannot grow memory without bound (10 min at 100 Hz).
const MAX_TICKS: usize = 60_000;

impl DemoRecorder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Records one tick; returns false (and records nothing) once the cap is reached.
    pub fn record(&mut self, tick: RecordedTick) -> bool {
        if self.ticks.len() >= MAX_TICKS {
            return false;
        }
        if !tick.provisional {
            for t in self.ticks.iter_mut().rev().take_while(|t| t.provisional) {
                t.frame.clone_from(&tick.frame);
                t.frame_pose = tick.frame_pose;
                t.provisional = false;
            }
        }
        self.ticks.push(tick);
        true
    }

    pub fn len(&self) -> usize {
        self.ticks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ticks.is_empty()
    }

    /// Time from the first motion of at least `start_motion_m` to the last tick: what a person
    /// would call the demonstration's duration.
    pub fn motion_duration_s(&self, start_motion_m: f64) -> f64 {
        let Some(first) = self.ticks.first() else {
            return 0.0;
        };
        let Some(last) = self.ticks.last() else {
            return 0.0;
        };
        let start = self
            .ticks
            .iter()
            .find(|t| (t.position - first.position).length() >= start_motion_m)
            .map_or(last.utime, |t| t.utime);
        (last.utime - start) as f64 * 1e-6
    }

    /// Where "go to start" returns to (base frame): the first recorded position, in the
    /// orientation the motion began in (at the first tick `start_motion_m` from it). A hand
    /// turned where it stands before moving sets the robot up: the policies learn the motion
    /// from there on, turned.
    pub fn start_pose(&self, start_motion_m: f64) -> Option<(DVec3, DQuat)> {
        let first = self.ticks.first()?;
        let moving = self
            .ticks
            .iter()
            .find(|t| (t.position - first.position).length() >= start_motion_m)
            .unwrap_or(first);
        Some((first.position, moving.orientation))
    }

    /// One segment per frame in order of first appearance; a frame visited twice gets both
    /// stretches in one segment (they are one frame's data).
    pub fn segments(&self) -> Vec<FrameSegment> {
        let Some(t0) = self.ticks.first().map(|t| t.utime) else {
            return Vec::new();
        };
        let mut out: Vec<FrameSegment> = Vec::new();
        for tick in &self.ticks {
            let local_p = tick.frame_pose.point_to_local(tick.position);
            let local_q = tick.frame_pose.rotation_to_local(tick.orientation);
            let t = (tick.utime - t0) as f64 * 1e-6;
            match out.iter_mut().find(|s| s.frame == tick.frame) {
                Some(seg) => seg.samples.push((t, local_p, local_q, tick.gripper_width)),
                None => out.push(FrameSegment {
                    frame: tick.frame.clone(),
                    frame_pose: tick.frame_pose,
                    samples: vec![(t, local_p, local_q, tick.gripper_width)],
                }),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick(us: i64, x: f64, frame: &str, pose: FramePose) -> RecordedTick {
        RecordedTick {
            utime: us,
            position: DVec3::new(x, 0.0, 0.3),
            orientation: DQuat::IDENTITY,
            gripper_width: 0.08,
            frame: frame.into(),
            frame_pose: pose,
            provisional: false,
        }
    }

    #[test]
    fn splits_by_frame_in_local_coordinates() {
        let object = FramePose {
            position: DVec3::new(0.5, 0.0, 0.0),
            orientation: DQuat::IDENTITY,
        };
        let goal = FramePose {
            position: DVec3::new(0.0, 0.5, 0.0),
            orientation: DQuat::IDENTITY,
        };
        let mut rec = DemoRecorder::new();
        for i in 0..10 {
            rec.record(tick(i * 10_000, 0.01 * i as f64, "object", object));
        }
        for i in 10..20 {
            rec.record(tick(i * 10_000, 0.01 * i as f64, "goal", goal));
        }
        let segs = rec.segments();
        assert_eq!(segs.len(), 2);
        assert_eq!(segs[0].frame, "object");
        assert_eq!(segs[0].samples.len(), 10);
        assert!((segs[0].samples[0].1 - DVec3::new(-0.5, 0.0, 0.3)).length() < 1e-12);
        assert!((segs[1].samples[0].1 - DVec3::new(0.1, -0.5, 0.3)).length() < 1e-12);
        assert!((segs[1].samples[0].0 - 0.1).abs() < 1e-12);
    }

    #[test]
    fn duration_counts_from_first_motion() {
        let mut rec = DemoRecorder::new();
        // Still for 1 s, then moving 1 cm per 100 ms for 1 s.
        for i in 0..10 {
            rec.record(tick(i * 100_000, 0.0, "world", FramePose::IDENTITY));
        }
        for i in 1..=10 {
            rec.record(tick(
                (9 + i) * 100_000,
                0.01 * i as f64,
                "world",
                FramePose::IDENTITY,
            ));
        }
        assert!((rec.motion_duration_s(0.005) - 0.9).abs() < 1e-9);
    }

    #[test]
    fn the_start_is_where_recording_began_turned_as_the_motion_began() {
        let mut rec = DemoRecorder::new();
        // Turned a quarter turn where it stood over 1 s, then moving along x.
        for i in 0..=10 {
            let turned = DQuat::from_rotation_z(0.157 * i as f64);
            rec.record(RecordedTick {
                orientation: turned,
                ..tick(i * 100_000, 0.0, "world", FramePose::IDENTITY)
            });
        }
        let turned = DQuat::from_rotation_z(1.57);
        for i in 1..=10 {
            rec.record(RecordedTick {
                orientation: turned,
                ..tick(
                    (10 + i) * 100_000,
                    0.01 * i as f64,
                    "world",
                    FramePose::IDENTITY,
                )
            });
        }
        let (p, q) = rec.start_pose(0.005).unwrap();
        assert_eq!(p, DVec3::new(0.0, 0.0, 0.3));
        assert!(q.angle_between(turned) < 1e-12, "{q}");
        assert_eq!(DemoRecorder::new().start_pose(0.005), None);
    }

    #[test]
    fn ticks_before_the_first_frame_join_it() {
        let object = FramePose {
            position: DVec3::new(0.5, 0.0, 0.0),
            orientation: DQuat::IDENTITY,
        };
        let mut rec = DemoRecorder::new();
        for i in 0..3 {
            rec.record(RecordedTick {
                provisional: true,
                ..tick(i * 10_000, 0.0, "world", FramePose::IDENTITY)
            });
        }
        rec.record(tick(30_000, 0.01, "object", object));
        let segs = rec.segments();
        assert_eq!(segs.len(), 1);
        assert_eq!(segs[0].samples.len(), 4);
        assert!((segs[0].samples[0].1 - DVec3::new(-0.5, 0.0, 0.3)).length() < 1e-12);
    }

    #[test]
    fn recording_is_capped() {
        let mut rec = DemoRecorder::new();
        for i in 0..MAX_TICKS as i64 {
            assert!(rec.record(tick(i, 0.0, "world", FramePose::IDENTITY)));
        }
        assert!(!rec.record(tick(0, 0.0, "world", FramePose::IDENTITY)));
        assert_eq!(rec.len(), MAX_TICKS);
    }
}
