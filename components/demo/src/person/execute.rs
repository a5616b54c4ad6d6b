//! Running a round: bringing the robot home and the object back, watching the execution
//! (guiding it back where the policy is unsure, stopping a round that failed or stalled), and
//! starting the next.

use super::*;

impl Person {
    /// Between rounds: send the robot to the start (unless it starts where it stands), put the
    /// object back once it is there, then start the next round; the reset asked for, if any.
    pub(super) fn prepare(
        &mut self,
        now_us: i64,
        sight: &Sight<'_>,
        seen: Seen,
        (since_us, sent_home, reset_us): (i64, bool, Option<i64>),
    ) -> Option<SimReset> {
        let (ee, object_state) = (seen.ee, seen.object_state);
        let mut reset = None;
        let home = sent_home
            && now_us - since_us > secs_us(self.temper.home_s)
            && sight
                .status
                .is_none_or(|s| s.phase == MudsStatus::PHASE_IDLE)
            && ee.is_some_and(|(_, v)| v.length() < self.temper.rest_speed)
            && sight.gripper.is_some_and(|g| self.fingers_open(g));
        let object_ready = object_state.is_none_or(|s| s == SimWorld::STATE_UPRIGHT);
        if !sent_home && now_us - since_us > secs_us(self.temper.look_s) {
            if std::mem::take(&mut self.stay_put) {
                // Where it stands is the start this time.
            } else {
                self.press(Teleop::CMD_GO_TO_START);
            }
            self.stage = Stage::Prepare {
                since_us,
                sent_home: true,
                reset_us,
            };
        } else if home && reset_us.is_none() {
            self.resets += 1;
            reset = Some(SimReset {
                utime: now_us,
                sequence: self.resets,
            });
            self.stage = Stage::Prepare {
                since_us,
                sent_home,
                reset_us: Some(now_us),
            };
        } else if home && !object_ready && reset_us.is_some_and(|t| now_us - t > RESET_REPEAT_US) {
            // The world has not reset: the request was lost. The same one again, each
            // step until it has (its sequence makes it one reset).
            reset = Some(SimReset {
                utime: now_us,
                sequence: self.resets,
            });
        } else if home
            && object_ready
            && reset_us.is_some_and(|t| now_us - t > secs_us(self.temper.reset_settle_s))
        {
            if std::mem::take(&mut self.demonstrate_next) {
                let at = ee.map_or(self.scene.start, |e| e.0);
                self.begin_demonstration(now_us, sight, at);
            } else {
                self.press(Teleop::CMD_EXECUTE);
                self.this_round = ThisRound::default();
                self.stage = Stage::Execute { since_us: now_us };
            }
        }
        reset
    }

    /// One step of watching an execution: stop it once it failed or stalled, guide it back
    /// where the policy is unsure, and correct it while teaching; the hand, when it is on the
    /// robot.
    pub(super) fn watch_execution(
        &mut self,
        now_us: i64,
        sight: &Sight<'_>,
        seen: Seen,
        since_us: i64,
        teleop: &mut Teleop,
    ) -> Option<SimHand> {
        let Seen {
            ee,
            object_state,
            object_pos,
        } = seen;
        let mut hand = None;
        // A person stops a round that has failed rather than watch it for long: the object
        // knocked over or dropped, or the hand held down on the table as long as a stall (a
        // brush against it on the way in is not that).
        let on_the_table =
            ee.is_some_and(|(p, _)| p.z < self.scene.object.z + self.temper.table_margin);
        holding_since(
            &mut self.this_round.on_the_table_since_us,
            on_the_table,
            now_us,
        );
        let held_down = self
            .this_round
            .on_the_table_since_us
            .is_some_and(|t| now_us - t >= secs_us(self.temper.stall_s));
        let failed = held_down
            || matches!(
                object_state,
                Some(SimWorld::STATE_TOPPLED | SimWorld::STATE_DROPPED)
            );
        // The person takes the arm back when it stops for uncertainty, or stands still
        // where the status line shows the policy unsure, and leads it until the policy
        // is sure again.
        let arrested = sight.status.is_some_and(|s| s.arrested);
        let unsure = arrested
            || sight
                .status
                .is_some_and(|s| s.normalised_variance > self.temper.guide_variance);
        let still_s = self
            .this_round
            .still_since_us
            .map_or(0.0, |t| (now_us - t) as f64 * 1e-6);
        let uncertain = arrested
            || (unsure && (self.this_round.guiding || still_s >= self.temper.guide_still_s));
        if let (Some(g), Some((p, _))) = (self.guide_back, ee) {
            // Holding the object at rest short of the shelf where the policy is sure
            // but does not carry it on: the person leads it on over the goal, where the
            // demonstration went, as they lead it out of an uncertain region.
            let over_goal = self.over_goal();
            let lead_on = self.holding
                && object_pos.is_some_and(|o| !self.at_the_shelf(o))
                && (self.this_round.leading_on
                    || (!unsure && still_s >= self.temper.guide_still_s))
                && p.distance(over_goal) > self.temper.guide_lead;
            self.this_round.leading_on = lead_on;
            // Where the demonstration passed: by the object before the pick, on the way
            // to the goal while carrying it.
            let to = if lead_on {
                Some(over_goal)
            } else if self.holding {
                Some(self.scene.goal + g.from_goal)
            } else if !self.this_round.grasped_seen {
                Some(object_pos.unwrap_or(self.scene.object) + g.from_object)
            } else {
                None
            };
            let p_to = to.unwrap_or(p);
            hand = self.guide(now_us, p, p_to, (uncertain || lead_on) && to.is_some());
        }
        let moving = ee.is_some_and(|(_, v)| v.length() > self.temper.rest_speed);
        if moving || self.this_round.still_since_us.is_none() {
            self.this_round.still_since_us = Some(now_us);
        }
        let stalled = self
            .this_round
            .still_since_us
            .is_some_and(|t| now_us - t > secs_us(self.temper.stall_s));
        if (failed || stalled) && !self.this_round.stop_pressed {
            self.press(Teleop::CMD_STOP);
            self.this_round.stop_pressed = true;
        }
        *teleop = self.teleop(now_us, true);
        if let Some(e) = sight
            .episodes
            .iter()
            .find(|e| e.kind != Episode::KIND_DEMONSTRATION)
        {
            self.stage = Stage::Settle {
                since_us: now_us,
                episode: (e.duration_s, e.feedback_s),
            };
        } else if self.teaching()
            && !self.plan.trial
            && now_us - since_us > secs_us(self.temper.reaction_s)
        {
            if let Some((p, v)) = ee {
                self.correct(now_us, p, v, object_pos, teleop);
                let meant = DVec3::from_array(teleop.attractor_correction);
                teleop.attractor_correction = self
                    .tremor
                    .shake(
                        now_us,
                        meant,
                        self.temper.stick_noise,
                        self.temper.stick_tremor_s,
                    )
                    .to_array();
                self.count_feedback(now_us, teleop);
            }
        }
        hand
    }

    /// The hand while guiding an arrested robot: it leads the end effector toward `to` at the
    /// demonstration's pace and lets go once the policy is certain again.
    pub(super) fn guide(
        &mut self,
        now_us: i64,
        p: DVec3,
        to: DVec3,
        arrested: bool,
    ) -> Option<SimHand> {
        let r = &mut self.this_round;
        if arrested {
            r.guided = true;
            r.guiding = true;
            let lead = (to - p).clamp_length_max(self.temper.guide_lead);
            return Some(self.hand(now_us, Some(p + lead)));
        }
        std::mem::take(&mut r.guiding).then(|| self.hand(now_us, None))
    }

    /// Adds this step to the time spent on each aspect the pad message corrects.
    pub(super) fn count_feedback(&mut self, now_us: i64, teleop: &Teleop) {
        let r = &mut self.this_round;
        let dt = r.last_correction_us.map_or(TELEOP_PERIOD_US, |t| {
            (now_us - t).clamp(0, 2 * TELEOP_PERIOD_US)
        });
        r.last_correction_us = Some(now_us);
        let active = [
            teleop.attractor_correction != [0.0; 3],
            teleop.gamma_step != 0,
            teleop.gripper_step != 0,
        ];
        for (t, on) in r.feedback_us.iter_mut().zip(active) {
            if on {
                *t += dt;
            }
        }
    }

    pub(super) fn start_round(&mut self, now_us: i64) {
        // Out of time for teaching: what the policy does now is what was taught.
        if self.teaching() && self.budget_us.is_some_and(|b| now_us >= b) {
            tracing::info!("teacher: teaching time is up; running the autonomous executions");
            self.begin_autonomous();
            if self.stage == Stage::Finished {
                return;
            }
        }
        self.stage = Stage::Prepare {
            since_us: now_us,
            sent_home: false,
            reset_us: None,
        };
    }
}
