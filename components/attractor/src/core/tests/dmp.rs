//! The DMP style: its attractor, τ from the stick, and its persistence.

use super::*;

fn dmp_cfg() -> AttractorConfig {
    let mut c = cfg();
    c.correction_style = CorrectionStyle::Dmp;
    c
}

/// Teleop holding the stick at `u` (base axes).
fn stick(t: &Teacher, us: i64, u: DVec3) -> Teleop {
    Teleop {
        attractor_correction: u.to_array(),
        ..t.hold(us)
    }
}

/// One execution in the DMP style with a robot that moves half way to the attractor every
/// 10 ms, the stick held at `u` throughout; returns the commands' attractors, the episodes,
/// and τ at the end of every tick.
fn dmp_round(
    core: &mut AttractorCore,
    t: &mut Teacher,
    us: &mut i64,
    u: DVec3,
) -> (Vec<DVec3>, Vec<Episode>, Vec<f64>) {
    execute_from(core, t, us, START);
    assert_eq!(core.phase(), Phase::Executing);
    let (mut p, mut targets, mut episodes, mut taus) = (START, Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3000 {
        *us += 10_000;
        let out = step_at_rest(core, *us, p, &[stick(t, *us, u)]);
        episodes.extend(out.episodes);
        if core.phase() != Phase::Executing {
            break;
        }
        taus.push(core.dmp_tau().expect("a DMP runs").1);
        let target = DVec3::from_array(out.command.unwrap().attractor_position);
        targets.push(target);
        p += (target - p) * 0.5;
    }
    (targets, episodes, taus)
}

#[test]
fn the_dmp_style_streams_the_dmp_attractor_and_the_policies_give_the_rest() {
    let (mut core, mut t, mut us) = trained_with(dmp_cfg());
    // Trained with the policy, from the same demonstration.
    let taught = core.policies()["world"]
        .dmp()
        .expect("a DMP per frame")
        .clone();
    assert!((taught.goal() - core.policies()["world"].taught_end_local()).length() < 1e-12);
    let labels = |core: &AttractorCore| {
        let gp = core.policies()["world"].policy().gp();
        gp.labels().to_vec()
    };
    let before = labels(&core);
    execute_from(&mut core, &mut t, &mut us, START);
    // The same DMP, started at the robot, stepped with the robot's positions.
    let mut reference = taught.clone();
    reference.start_at(START, DVec3::ZERO);
    // The execute step was its first (dt 0).
    reference.step(0.0, START, DVec3::ZERO);
    let mut p = START;
    let mut episodes = Vec::new();
    for k in 0..3000 {
        us += 10_000;
        let u = if (100..150).contains(&k) {
            DVec3::new(0.0, 0.0, 0.5)
        } else {
            DVec3::ZERO
        };
        let out = step_at_rest(&mut core, us, p, &[stick(&t, us, u)]);
        episodes.extend(out.episodes);
        if core.phase() != Phase::Executing {
            break;
        }
        let want = reference.step(0.01, p, u);
        let cmd = out.command.unwrap();
        assert_eq!(cmd.kind, FrankaCommand::KIND_IMPEDANCE);
        let got = DVec3::from_array(cmd.attractor_position);
        assert!(
            (got - want.attractor).length() < 1e-12,
            "tick {k}: {got} vs {want:?}"
        );
        assert_eq!(cmd.stiffness_translational, [600.0; 3]);
        // Orientation from the MUDS policy: the taught one (pointing down).
        let q = quat_from_wxyz(cmd.attractor_orientation).unwrap();
        assert!(q.angle_between(quat_from_wxyz([0.0, 1.0, 0.0, 0.0]).unwrap()) < 1e-6);
        if let Some(s) = out.status {
            assert_eq!(s.correction_style, MudsStatus::STYLE_DMP);
        }
        let g = out.gripper_target.expect("the gripper follows the policy");
        assert!(g.active && (g.width - 0.08).abs() < 1e-9);
        p += (got - p) * 0.5;
    }
    assert_eq!(episodes.len(), 1);
    assert_eq!(episodes[0].note, "goal reached");
    assert_eq!(episodes[0].kind, Episode::KIND_CORRECTION_ROUND);
    assert!(episodes[0].feedback_s > 0.4 && episodes[0].feedback_s < 0.6);
    // The stick went to the DMP, not into the MUDS policies.
    assert_eq!(labels(&core), before);
    // The style button does not leave the baseline.
    us += 10_000;
    let toggle = t.say(us, Teleop::CMD_TOGGLE_STYLE);
    let dropped = core.dropped_inputs();
    step_at_rest(&mut core, us, p, &[toggle]);
    assert_eq!(
        (core.style(), core.dropped_inputs()),
        (CorrectionStyle::Dmp, dropped + 1)
    );
}

#[test]
fn tau_follows_the_stick_along_or_against_the_motion_and_a_corrected_round_teaches_the_dmp() {
    let dir = (END - START).normalize();
    let mut taus = Vec::new();
    let mut learned = Vec::new();
    for u in [DVec3::ZERO, 0.5 * dir, -0.5 * dir] {
        let (mut core, mut t, mut us) = trained_with(dmp_cfg());
        let tau0 = core.policies()["world"].dmp().unwrap().nominal_tau();
        let (_, episodes, tau) = dmp_round(&mut core, &mut t, &mut us, u);
        // The extreme τ of the round, away from the nominal.
        let far = tau
            .iter()
            .copied()
            .max_by(|a, b| (a - tau0).abs().total_cmp(&(b - tau0).abs()))
            .unwrap();
        taus.push((tau0, far, episodes));
        learned.push(core.policies()["world"].dmp().unwrap().nominal_tau() / tau0);
    }
    let (tau0, free, ref e) = taus[0];
    assert_eq!(e[0].note, "goal reached");
    // Uncorrected, the robot's small lag slows the phase a little, and nothing is learned.
    assert!(free > tau0 && free < 1.05 * tau0, "{free} vs {tau0}");
    assert_eq!(learned[0], 1.0);
    // Pushed ahead: the phase hurries (τ shrinks), the round is shorter and the DMP learns
    // the faster motion.
    let (_, ahead, ref e) = taus[1];
    assert!(ahead < 0.7 * tau0, "{ahead} vs {tau0}");
    assert_eq!(e[0].note, "goal reached");
    assert!(e[0].duration_s < taus[0].2[0].duration_s);
    assert!(learned[1] < 0.9, "learned τ ratio {}", learned[1]);
    // Held back: it slows down (τ grows).
    let (_, behind, _) = taus[2];
    assert!(behind > 1.4 * tau0, "{behind} vs {tau0}");
}

#[test]
fn a_corrected_dmp_is_saved_and_loaded_and_reset_returns_to_the_demonstration() {
    let (mut core, mut t, mut us) = trained_with(dmp_cfg());
    let tau0 = core.policies()["world"].dmp().unwrap().nominal_tau();
    // Sideways: the learned path moves over by about the correction.
    let side = DVec3::new(0.0, 0.0, 0.5);
    let (_, episodes, _) = dmp_round(&mut core, &mut t, &mut us, side);
    assert_eq!(episodes[0].note, "goal reached");
    let learned = core.policies()["world"].dmp().unwrap().clone();
    assert!(core.policies()["world"].meta.dmp_path.is_some());
    assert!(learned.goal().z > END.z + 0.015, "goal {}", learned.goal());
    let dir = tempfile::tempdir().unwrap();
    crate::store::save_policies(dir.path(), core.policies()).unwrap();
    let mut loaded = crate::store::load_policies(dir.path()).unwrap();
    let dmp = loaded
        .get_mut("world")
        .unwrap()
        .dmp_mut(&AttractorConfig::default().dmp)
        .unwrap();
    assert!((dmp.goal() - learned.goal()).length() < 1e-12);
    assert!((dmp.nominal_tau() - learned.nominal_tau()).abs() < 1e-12);
    // A core started with the loaded policies runs the learned DMP.
    let mut again = AttractorCore::new(dmp_cfg());
    again.install_policies(loaded);
    let (targets, _, _) = dmp_round(&mut again, &mut t, &mut us, DVec3::ZERO);
    assert!(targets.last().unwrap().z > END.z + 0.01);
    // Reset: the demonstration's DMP again.
    us += 10_000;
    let reset = t.say(us, Teleop::CMD_RESET);
    step_at_rest(&mut core, us, START, &[reset]);
    assert!(core.policies()["world"].meta.dmp_path.is_none());
    let (targets, _, _) = dmp_round(&mut core, &mut t, &mut us, DVec3::ZERO);
    assert!((targets.last().unwrap().z - END.z).abs() < 0.005);
    assert_eq!(core.policies()["world"].dmp().unwrap().nominal_tau(), tau0);
    // Policies saved by a MUDS style carry no DMP path: their files are as before.
    let (muds, _, _) = trained();
    let other = tempfile::tempdir().unwrap();
    crate::store::save_policies(other.path(), muds.policies()).unwrap();
    let meta = std::fs::read_to_string(other.path().join("world.meta.json")).unwrap();
    assert!(!meta.contains("dmp"), "{meta}");
}

#[test]
fn a_round_cut_short_teaches_the_corrected_part_and_keeps_the_rest_of_the_path() {
    let (mut core, mut t, mut us) = trained_with(dmp_cfg());
    let taught = core.policies()["world"].dmp().unwrap().clone();
    execute_from(&mut core, &mut t, &mut us, START);
    // 1 s pushed sideways, 0.5 s free, then the dead-man is let go half way.
    let mut p = START;
    for k in 0..150 {
        us += 10_000;
        let u = if k < 100 {
            DVec3::new(0.0, 0.0, 0.5)
        } else {
            DVec3::ZERO
        };
        let out = step_at_rest(&mut core, us, p, &[stick(&t, us, u)]);
        p += (DVec3::from_array(out.command.unwrap().attractor_position) - p) * 0.5;
    }
    us += 10_000;
    let released = Teleop {
        deadman: false,
        ..t.hold(us)
    };
    let out = step_at_rest(&mut core, us, p, &[released]);
    assert_eq!(out.episodes[0].outcome, Episode::OUTCOME_ABORTED);
    let fp = &core.policies()["world"];
    let learned = fp.dmp().unwrap();
    // The corrected part moved up by about the correction; the rest, and the goal, stayed.
    let path = fp.dmp_path();
    let highest = path.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    assert!(highest > START.z + 0.015, "{highest}");
    assert!((learned.goal() - taught.goal()).length() < 1e-3);
    assert!((learned.nominal_tau() - taught.nominal_tau()).abs() < 0.3);
}
