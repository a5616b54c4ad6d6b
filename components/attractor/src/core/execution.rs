//! Running an execution: each 10 ms tick queries the active frame's policy at the robot,
//! spreads the teacher's corrections into it and commands the attractor; the `dmp` style's
//! primitives run and learn here too.

use super::*;

impl AttractorCore {
    pub(super) fn tick(&mut self, now_us: i64, out: &mut Outputs) {
        let Some(state) = self.state.clone() else {
            return;
        };
        if self.robot_unseen(now_us, out) {
            return;
        }
        let x = DVec3::from_array(state.position);
        let q = quat_from_wxyz(state.orientation).unwrap_or(DQuat::IDENTITY);
        let speed = DVec3::from_array(state.linear_velocity).length();
        let deadman = self.deadman_held(now_us);
        let teleop = self.last_teleop.clone().filter(|_| deadman);
        let frame_pose =
            FramePose::from_lcm(self.frame.position, self.frame.orientation).unwrap_or_default();
        if !matches!(self.phase, Phase::Idle | Phase::Training) {
            self.hold_pose = None;
        }
        let gamma_steps = std::mem::take(&mut self.pending_gamma_steps);
        let gripper_steps = std::mem::take(&mut self.pending_gripper_steps);
        match self.phase {
            Phase::Idle | Phase::Training => {
                // Hold where the robot was when it became idle: re-targeting the measured pose
                // every tick would let a payload drag it down.
                let (hx, hq) = *self.hold_pose.get_or_insert((x, q));
                out.command = Some(self.command(
                    &state,
                    FrankaCommand::KIND_HOLD,
                    hx,
                    hq,
                    self.cfg.hold_stiffness,
                    deadman,
                ));
                out.gripper_target = Some(GripperTarget {
                    utime: now_us,
                    active: false,
                    width: self.taught_width,
                    ..Default::default()
                });
            }
            Phase::Recording => {
                if gripper_steps < 0 {
                    self.taught_width = self.cfg.closed_width;
                } else if gripper_steps > 0 {
                    self.taught_width = self.cfg.open_width;
                }
                self.recorder.record(RecordedTick {
                    utime: now_us,
                    position: x,
                    orientation: q,
                    gripper_width: self.taught_width,
                    frame: self.frame.frame.clone(),
                    frame_pose,
                    provisional: !self.frame_heard,
                });
                out.command =
                    Some(self.command(&state, FrankaCommand::KIND_COMPLIANT, x, q, 0.0, true));
                out.gripper_target = Some(GripperTarget {
                    utime: now_us,
                    active: true,
                    width: self.taught_width,
                    confidence: 1.0,
                    closing_distance: -1.0,
                    speed,
                });
            }
            Phase::GoingToStart => {
                let Some((p, r)) = self.start_pose else {
                    return;
                };
                if (x - p).length() < self.cfg.start_tolerance_m && speed < self.cfg.goal_speed_m_s
                {
                    self.phase = Phase::Idle;
                }
                out.command = Some(self.command(
                    &state,
                    FrankaCommand::KIND_GO_TO,
                    p,
                    r,
                    self.cfg.hold_stiffness,
                    deadman,
                ));
                // The start includes the hand: every demonstration begins open.
                out.gripper_target = Some(GripperTarget {
                    utime: now_us,
                    active: true,
                    width: self.cfg.open_width,
                    confidence: 1.0,
                    closing_distance: -1.0,
                    speed,
                });
            }
            Phase::Executing => {
                let steps = (gamma_steps, gripper_steps);
                self.execute(
                    now_us, &state, x, q, frame_pose, teleop, steps, deadman, out,
                )
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn execute(
        &mut self,
        now_us: i64,
        state: &FrankaState,
        x: DVec3,
        q: DQuat,
        frame_pose: FramePose,
        teleop: Option<Teleop>,
        (gamma_steps, gripper_steps): (i32, i32),
        deadman: bool,
        out: &mut Outputs,
    ) {
        if !deadman {
            let why = if self.last_teleop.as_ref().is_some_and(|t| !t.connected) {
                "gamepad disconnected"
            } else {
                "dead-man released"
            };
            let ended = (Episode::OUTCOME_ABORTED, why);
            self.end_and_hold(now_us, state, (x, q), ended, false, out);
            return;
        }
        if self.frame.arrest {
            let note = format!("frame arrest: {}", self.frame.reason);
            self.arrest(now_us, state, (x, q), &note, out);
            return;
        }
        let frame_name = self.frame.frame.clone();
        let style = self.style;
        let dead_zone = self.cfg.muds.dead_zone;
        if style == CorrectionStyle::Dmp {
            self.dmp_frame_change(&frame_name);
        }
        let Some(policy) = self.policies.get_mut(&frame_name) else {
            self.drop_input(DropReason::NoPolicy);
            let note = format!("no policy for frame {frame_name}");
            self.arrest(now_us, state, (x, q), &note, out);
            return;
        };
        let x_local = frame_pose.point_to_local(x);
        let q_local = frame_pose.rotation_to_local(q);
        // Corrections first, so this tick's command already follows them.
        let mut corrected = false;
        let mut stick = DVec3::ZERO;
        if let Some(t) = &teleop {
            let u = DVec3::from_array(t.attractor_correction)
                .clamp(DVec3::splat(-1.0), DVec3::splat(1.0));
            let u = DVec3::select(u.abs().cmpgt(DVec3::splat(dead_zone)), u, DVec3::ZERO);
            if u != DVec3::ZERO && u.is_finite() {
                stick = frame_pose.vector_to_local(u);
                // The DMP takes the stick itself (below); the MUDS policies are not reshaped.
                if style != CorrectionStyle::Dmp {
                    policy.correct_attractor(x_local, stick, style);
                }
                corrected = true;
            }
        }
        if gamma_steps != 0 && style == CorrectionStyle::GammaBounded {
            for _ in 0..gamma_steps.unsigned_abs() {
                policy.correct_gamma(x_local, gamma_steps.signum() as i8);
            }
            corrected = true;
        }
        for _ in 0..gripper_steps.unsigned_abs() {
            policy.correct_gripper(x_local, gripper_steps.signum() as i8);
            corrected = true;
        }
        let mut query = policy.query(x_local, q_local, style);
        let speed = DVec3::from_array(state.linear_velocity).length();
        let mut taught_end = policy.taught_end_local();
        if style == CorrectionStyle::Dmp {
            // Position from the DMP (p_d + ε, τ adapting to the robot's lead or lag), at the
            // MUDS stiffness without its raise or arrest; orientation and gripper from the
            // MUDS policies at the robot's position, as the paper's baseline.
            let v_local = frame_pose.vector_to_local(DVec3::from_array(state.linear_velocity));
            let dmp = match policy.dmp_mut(&self.cfg.dmp) {
                Ok(d) => d,
                Err(e) => {
                    let note = format!("no DMP for frame {frame_name}: {e}");
                    self.arrest(now_us, state, (x, q), &note, out);
                    return;
                }
            };
            let run = self.dmp_run.get_or_insert_with(|| {
                dmp.start_at(x_local, v_local);
                tracing::debug!(frame = %frame_name, tau = dmp.tau(), "attractor: DMP started");
                DmpRun {
                    frame: frame_name.clone(),
                    start_us: now_us,
                    last_us: now_us,
                    path: Vec::new(),
                    phase: 1.0,
                    eps: DVec3::ZERO,
                    corrected: false,
                }
            });
            let dt = now_us.saturating_sub(run.last_us).max(0) as f64 * 1e-6;
            run.last_us = now_us;
            let c = dmp.step(dt, x_local, stick);
            // Past the learned motion's nominal end (s < e^−α_s) the DMP only settles on its
            // goal: that is no longer the path.
            let within = c.phase >= (-dmp.config().alpha_s).exp();
            if within && run.path.len() < MAX_DMP_PATH {
                run.path
                    .push(((now_us - run.start_us) as f64 * 1e-6, c.attractor));
                run.phase = c.phase;
                run.eps = c.attractor - c.desired;
                run.corrected |= stick != DVec3::ZERO;
            }
            taught_end = dmp.goal();
            let k = self.cfg.muds.stiffness;
            query.position = c.attractor;
            query.stiffness_translational = [k; 3];
            query.stiffness_rotational = self.cfg.muds.rotational_stiffness;
            query.attractor_norm = (c.attractor - x_local).length();
            query.arrested = false;
        }
        let final_frame = self.final_frame.as_deref() == Some(frame_name.as_str());
        // Once the object is let go in the last frame, what is left is coming to rest where
        // the motion was taught to end: not a point to pass through.
        let letting_go = query.gripper_width >= self.cfg.close_threshold;
        if self.cfg.hold_at_taught_end && final_frame && letting_go && style != CorrectionStyle::Dmp
        {
            if let Some(heading) = policy.taught_end_heading(self.cfg.goal_tolerance_m) {
                query.hold_at_end(x_local, taught_end, heading, self.cfg.muds.attractor_bound);
            }
        }
        let reached = final_frame
            && (x_local - taught_end).length() < self.cfg.goal_tolerance_m
            && speed < self.cfg.goal_speed_m_s;
        let closing_distance = policy.closing_distance(x_local, self.cfg.close_threshold);
        let target_p = frame_pose.point_to_base(query.position);
        let target_q = frame_pose.rotation_to_base(query.orientation);
        let mut cmd = self.command(
            state,
            FrankaCommand::KIND_IMPEDANCE,
            target_p,
            target_q,
            0.0,
            true,
        );
        // Stiffness is per axis of the policy frame; the frames of the paper's set-up are upright,
        // so per-axis magnitudes carry over to the base frame.
        cmd.stiffness_translational = query.stiffness_translational;
        cmd.stiffness_rotational = [query.stiffness_rotational; 3];
        out.command = Some(cmd);
        out.gripper_target = Some(GripperTarget {
            utime: now_us,
            active: true,
            width: query.gripper_width,
            confidence: (1.0 - query.normalised_variance).clamp(0.0, 1.0),
            closing_distance,
            speed,
        });
        self.last_query = Some(query);
        // A correction seen at this tick stood for the span since the last tick (capped at two
        // periods, so a stall of the loop is not counted as the teacher's time).
        let span = self
            .last_tick_us
            .map_or(self.command_schedule.period_us(), |t| {
                now_us
                    .saturating_sub(t)
                    .clamp(0, 2 * self.command_schedule.period_us())
            });
        if let Some(exec) = self.execution.as_mut() {
            if corrected {
                exec.feedback_us = exec.feedback_us.saturating_add(span);
                exec.corrected = true;
            }
            let elapsed_s = (now_us - exec.start_utime) as f64 * 1e-6;
            if reached {
                self.end_execution(now_us, Episode::OUTCOME_NONE, "goal reached", out);
            } else if elapsed_s > self.cfg.execution_timeout_s {
                self.end_execution(now_us, Episode::OUTCOME_ARRESTED, "execution timeout", out);
            }
        }
    }

    /// The `dmp` style: the active frame changed during the execution. The part of the motion
    /// in the frame left ends (and teaches its DMP); the new frame's DMP starts at this step.
    fn dmp_frame_change(&mut self, frame: &str) {
        if let Some(run) = self.dmp_run.take_if(|r| r.frame != frame) {
            self.learn_dmp_part(run);
        }
    }

    /// A part of the motion has ended (the frame changed, or the execution ended however it
    /// did). Corrected with the stick, the frame's DMP learns it, as progressive automation
    /// learns online where the motion went (Kastritsi et al.): its new path is the commanded
    /// attractor p_d + ε over the part's real time, and, where the part was cut short of the
    /// motion's nominal end, the rest of the old path from that phase on, shifted by the ε held
    /// at the cut. The new nominal τ is that path's duration. Uncorrected, nothing changes.
    pub(super) fn learn_dmp_part(&mut self, run: DmpRun) {
        if !run.corrected {
            return;
        }
        let Some(policy) = self.policies.get_mut(&run.frame) else {
            return;
        };
        let Some(dmp) = policy.dmp() else {
            return;
        };
        let tau_before = dmp.nominal_tau();
        // The nominal time of the phase the part got to: s = exp(−α_s t/τ₀).
        let cut_s = -tau_before * run.phase.max(1e-300).ln() / dmp.config().alpha_s;
        let last_s = run.path.last().map_or(0.0, |p| p.0);
        let rate = policy.dmp_rate_hz();
        let mut path = run.path;
        for (i, p) in policy.dmp_path().into_iter().enumerate() {
            let t = i as f64 / rate;
            if t > cut_s + 1e-9 {
                path.push((last_s + t - cut_s, p + run.eps));
            }
        }
        match policy.learn_dmp_path(&path, &self.cfg.dmp) {
            Ok(()) => tracing::info!(
                frame = %run.frame,
                tau_before_s = tau_before,
                tau_s = policy.dmp().map(|d| d.nominal_tau()),
                "attractor: the DMP learned the corrected path"
            ),
            Err(e) => {
                tracing::warn!(frame = %run.frame, error = %e, "attractor: the DMP kept its path")
            }
        }
    }
}
