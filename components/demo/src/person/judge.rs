//! Judging a round: its outcome, what it teaches the person, and the plan for the next one.

use super::*;

impl Person {
    pub(super) fn judge(
        &mut self,
        object_state: Option<i8>,
        (exec_time_s, feedback_s): (f64, f64),
        gripper: Option<&GripperState>,
    ) {
        let outcome = match object_state {
            Some(SimWorld::STATE_PLACED) => Outcome::Success,
            Some(SimWorld::STATE_TOPPLED) => Outcome::Toppled,
            Some(SimWorld::STATE_DROPPED) => Outcome::Dropped,
            _ if !self.this_round.grasped_seen
                && gripper.is_some_and(|g| g.width < self.temper.closed_width) =>
            {
                Outcome::Missed
            }
            _ => Outcome::Stopped,
        };
        let autonomous = !self.teaching();
        // A hands-off trial is a round of the teaching the person left alone.
        let trial = std::mem::take(&mut self.plan.trial);
        self.round += 1;
        self.records.push(RoundRecord {
            round: self.round,
            autonomous,
            trial,
            exec_time_s,
            feedback_s,
            feedback_by_aspect_s: self.this_round.feedback_us.map(|us| us as f64 * 1e-6),
            guided: self.this_round.guided,
            outcome,
        });
        tracing::info!(
            round = self.round,
            autonomous,
            trial,
            exec_time_s,
            outcome = outcome.name(),
            "teacher: round judged"
        );
        // A grasp that held: steering the approach down or across is in the policy now
        // (whatever the round goes on to say).
        if self.this_round.grasped_seen {
            self.plan.steer_down = false;
            self.plan.steer_approach = None;
        }
        if let Some(left) = self.autonomous_left.as_mut() {
            *left = left.saturating_sub(1);
            if *left == 0 {
                self.stage = Stage::Finished;
            }
            return;
        }
        // A corrected round that makes the targets (with a margin) earns hands-off trials.
        // The targets are about the mean over executions and one trial is one draw of the
        // gripper's delay (a pick on the move pushes the object until the fingers hold it, so
        // the draw sets the time), so the person judges the mean of `trials` successful trials
        // in a row.
        let aim = if trial {
            self.temper.trial_aim
        } else {
            self.temper.aim
        };
        let success = outcome == Outcome::Success;
        if success && !trial && !autonomous {
            let motion_s = exec_time_s - self.this_round.pushed_s();
            self.plan.note_speed(exec_time_s, motion_s, &self.temper);
        }
        // The targets, or, once the rounds stopped getting faster, the speed they settled at.
        let settled = self
            .plan
            .settled_s
            .map(|s| s * (1.0 + self.temper.plateau_slack));
        // The target time: the set one, or the demonstration sped up as much, if shorter.
        let target_s = self
            .temper
            .target_time_s
            .min(self.demo_time_s / self.temper.target_speedup);
        let meets = |t: f64, aim: f64| t <= target_s * aim || settled.is_some_and(|s| t <= s);
        let mut fast_enough = meets(exec_time_s, aim);
        let mut more_trials = false;
        if trial && success {
            self.plan.trial_times_s.push(exec_time_s);
            let n = self.plan.trial_times_s.len();
            // One trial clearly slower than the targets ends the trials before settling: the
            // person sees the policy is not there yet.
            let clearly_slow =
                settled.is_none() && !meets(exec_time_s / (1.0 + self.temper.trial_slack), aim);
            // In doubt (a trial of the teaching failed, or one of this set missed the targets),
            // the person watches more of them.
            let missed_targets = self.plan.trial_times_s.iter().any(|&t| !meets(t, aim));
            let wanted = if self.plan.trial_failed || missed_targets {
                self.temper.trials_in_doubt
            } else {
                self.temper.trials
            };
            // A trial that stood at the object waiting for the fingers is not the pick on
            // the move being taught: back to correcting, unless it came back as often before.
            // A grasp that holds hands-off comes first, and more corrections can undo it: not
            // once a trial of this teaching failed, nor when adapting policies taught before (a
            // field reshaped to a moved object is undone by a few more rounds).
            let stood = self.this_round.stood_at_object
                && !self.adapting
                && !self.plan.trial_failed
                && self.plan.trials_stood < self.temper.stood_trials;
            if stood {
                self.plan.trials_stood += 1;
                self.plan.trial_times_s.clear();
            } else if n >= wanted as usize {
                let mean = self.plan.trial_times_s.iter().sum::<f64>() / n as f64;
                // Settled, hands-off no faster than the last hands-off set: the corrections
                // in between did not speed the policy up either, so this is as fast as it gets.
                let no_faster = self.plan.settled_s.is_some()
                    && self
                        .plan
                        .last_set_mean_s
                        .is_some_and(|m| mean > m - self.temper.plateau_gain_s);
                if meets(mean, aim) || no_faster {
                    self.begin_autonomous();
                    return;
                }
                fast_enough = false;
                self.plan.trial_times_s.clear();
                if self.plan.settled_s.is_some() {
                    self.plan.last_set_mean_s = Some(mean);
                }
            } else if clearly_slow {
                // Not a set to judge: back to correcting.
                fast_enough = false;
                self.plan.trial_times_s.clear();
            } else {
                more_trials = true;
            }
        } else {
            self.plan.trial_failed |= trial;
            self.plan.trial_times_s.clear();
        }
        if self.teaching_rounds() >= self.round_limit {
            if self.restarts_left > 0 {
                self.start_over();
                return;
            }
            tracing::warn!(
                rounds = self.teaching_rounds(),
                "teacher: round limit reached; running the autonomous executions"
            );
            self.begin_autonomous();
            return;
        }
        if more_trials || (!trial && success && fast_enough) {
            // Fast enough: should a trial fail (a grasp, not the speed), the person corrects
            // the next round without hurrying it.
            self.plan.trial = true;
            self.plan.speed_up = false;
            return;
        }
        // Adjust the plan for the next round (the paper's order: speed, then gripper timing).
        // Where the object was let go decides whether it is steered next round.
        self.plan.steer_near = match (outcome, self.this_round.released_at) {
            (Outcome::Dropped | Outcome::Success, Some(at)) => {
                (self.miss(at).length() > 1e-3).then_some(at)
            }
            _ => self.plan.steer_near,
        };
        // A grasp that closed beside the object: steer the next approach over by as much (until
        // a grasp holds, above).
        // Beside on the other side from last time: the steering overshot, steer more gently.
        let beside = self
            .this_round
            .object_beside_at_closing
            .filter(|b| b.length() > self.temper.beside_margin && !self.this_round.grasped_seen);
        if let Some(b) = beside {
            if self.plan.last_beside.is_some_and(|last| last.dot(b) < 0.0) {
                self.plan.steer_gain *= self.temper.overshot_steer;
            }
            self.plan.last_beside = Some(b);
        }
        let grasp_failed =
            !self.this_round.grasped_seen && matches!(outcome, Outcome::Missed | Outcome::Stopped);
        if grasp_failed && beside.is_some() {
            self.plan.steer_approach = beside;
        }
        // A grasp that failed with the hand passing over or beside the object too high to
        // carry it into the fingers: steer the next approach down as it comes in (until a
        // grasp holds, above).
        let grasp_z = self.grasp_point().z;
        let came_high = self
            .this_round
            .lowest_over_object
            .is_some_and(|z| z - grasp_z >= self.temper.above_margin);
        if grasp_failed && came_high {
            self.plan.steer_down = true;
        }
        // A round that failed says nothing of the speed (it ended early, or slow): the person
        // goes on speeding up, or not, as before it. But where γ does nothing, they hurry
        // with the stick, which the field spreads along the way in too: after knocking the
        // object over they stop hurrying until a round succeeds. The further off the speed,
        // the more often they press γ+.
        if outcome == Outcome::Toppled && !self.gamma_works {
            self.plan.speed_up = false;
        }
        if success {
            self.plan.speed_up = !fast_enough;
            // (`max` first: a time that is not a number leaves the usual rate.)
            self.plan.hurry = (exec_time_s / (target_s * aim))
                .max(1.0)
                .min(self.temper.max_press_rate);
        }
        self.plan.slow_down_near_object = outcome == Outcome::Toppled;
        // Closed on nothing: too early if the object was still ahead of the fingers when they
        // shut (close later), too late if it was already between or past them and got away
        // (close earlier). The object slipped away before the fingers came: close earlier.
        let earlier = match outcome {
            Outcome::Missed => Some(self.closed_too_late()),
            Outcome::Stopped if !self.this_round.grasped_seen => Some(true),
            _ => None,
        };
        if let Some(earlier) = earlier {
            let step = if earlier { 1.0 } else { -1.0 } * self.temper.close_lead_step_s;
            self.plan.close_lead_s = (self.plan.close_lead_s + step)
                .clamp(self.temper.min_close_lead_s, self.temper.max_close_lead_s);
        }
    }

    /// The object fell over when the hand met it at `speed`: meet it slower from now on.
    pub(super) fn learn_topple_speed(&mut self, speed: f64) {
        let gentler = (self.temper.topple_margin * speed).max(self.temper.min_contact_speed);
        if gentler < self.plan.contact_speed {
            tracing::debug!(
                speed,
                contact_speed = gentler,
                "teacher: approaching more gently"
            );
            self.plan.contact_speed = gentler;
        }
    }

    /// From now on: the dead-man held, no corrections.
    pub(super) fn begin_autonomous(&mut self) {
        self.autonomous_left = Some(self.autonomous_runs);
        self.demonstrate_next = false;
        if self.autonomous_runs == 0 {
            self.stage = Stage::Finished;
        }
    }

    /// The fingers shut past the object's width with it already at or past them (not ahead
    /// by more than its radius and the touch margin) and not still below them: a miss then
    /// came from closing too late. Shut over its top, they closed before the hand came down.
    fn closed_too_late(&self) -> bool {
        !self.this_round.closed_over_object
            && self
                .this_round
                .object_ahead_at_closing
                .is_some_and(|ahead| ahead < self.scene.object_radius + self.temper.touch_margin)
    }
}
