//! The whole teaching flow in one process: the shim on the simulator, the attractor generator,
//! the frame switcher, the gripper scheduler and the scripted teacher, stepped in lockstep over
//! one memq bus, with every message recorded to an LCM log in simulated time.

use crate::person::{Acts, Outcome, Person, RoundRecord, Scene, Sight, Temperament};
use anyhow::Context;
use fluentpick_lcm::log::LogWriter;
use fluentpick_lcm::{Lcm, Subscription, TypedSubscription};
use fluentpick_msgs::channels as ch;
use fluentpick_msgs::fluentpick::{Episode, FrankaState, GripperState, MudsStatus, SimWorld};
use fluentpick_node::{Lockstep, Node, NodeError, Ports};
use fluentpick_system::{Configs, NodeKind, System, Timing};
use glam::DVec3;
use std::path::{Path, PathBuf};

/// The scripted teacher on the bus, as a node of the lockstep run.
struct PersonNode {
    person: Person,
    lcm: Lcm,
    robot: TypedSubscription<FrankaState>,
    world: TypedSubscription<SimWorld>,
    gripper: TypedSubscription<GripperState>,
    status: TypedSubscription<MudsStatus>,
    episodes: TypedSubscription<Episode>,
    next_us: i64,
    last: Last,
    /// End-effector paths for the pictures: the demonstration, and every execution in order
    /// (one per round the person judges).
    demo_path: Vec<DVec3>,
    exec_paths: Vec<Vec<DVec3>>,
    was_executing: bool,
}

#[derive(Default)]
struct Last {
    robot: Option<FrankaState>,
    world: Option<SimWorld>,
    gripper: Option<GripperState>,
    status: Option<MudsStatus>,
}

fn latest<M: fluentpick_lcm::Message>(sub: &TypedSubscription<M>, slot: &mut Option<M>) {
    if let Some((_, m)) = sub.latest() {
        *slot = Some(m);
    }
}

impl PersonNode {
    fn new(person: Person, lcm: &Lcm) -> anyhow::Result<Self> {
        Ok(Self {
            person,
            lcm: lcm.clone(),
            // A person sees the robot and the world, not their messages: injected bus faults
            // (`DemoOptions::bus_faults`) are the robot's network, not the teacher's eyes.
            robot: lcm.subscribe_typed_unfaulted(ch::FRANKA_STATE.name)?,
            world: lcm.subscribe_typed_unfaulted(ch::SIM_WORLD.name)?,
            gripper: lcm.subscribe_typed_unfaulted(ch::FRANKA_GRIPPER_STATE.name)?,
            status: lcm.subscribe_typed_unfaulted(ch::MUDS_STATUS.name)?,
            episodes: lcm.subscribe_typed_unfaulted(ch::EPISODE.name)?,
            next_us: 0,
            last: Last::default(),
            demo_path: Vec::new(),
            exec_paths: Vec::new(),
            was_executing: false,
        })
    }
}

impl Node for PersonNode {
    fn name(&self) -> &str {
        "teacher"
    }

    fn ports(&self) -> Ports {
        Ports::new(
            [
                ch::FRANKA_STATE.name,
                ch::SIM_WORLD.name,
                ch::FRANKA_GRIPPER_STATE.name,
                ch::MUDS_STATUS.name,
                ch::EPISODE.name,
            ],
            [ch::SIM_RESET.name, ch::SIM_HAND.name, ch::TELEOP.name],
        )
    }

    /// A person acts at about 100 Hz.
    fn period_us(&self) -> i64 {
        10_000
    }

    fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
        latest(&self.robot, &mut self.last.robot);
        latest(&self.world, &mut self.last.world);
        latest(&self.gripper, &mut self.last.gripper);
        latest(&self.status, &mut self.last.status);
        let episodes: Vec<Episode> = std::iter::from_fn(|| self.episodes.try_recv())
            .map(|(_, e)| e)
            .collect();
        // An episode is never missed because they queue.
        if now_us < self.next_us && episodes.is_empty() {
            return Ok(());
        }
        self.next_us = now_us + self.period_us();
        if let (Some(r), Some(s)) = (&self.last.robot, &self.last.status) {
            let p = DVec3::from_array(r.position);
            let executing = s.phase == MudsStatus::PHASE_EXECUTING;
            if s.phase == MudsStatus::PHASE_RECORDING {
                self.demo_path.push(p);
            }
            if executing && !self.was_executing {
                self.exec_paths.push(Vec::new());
            }
            if let Some(path) = self.exec_paths.last_mut().filter(|_| executing) {
                path.push(p);
            }
            self.was_executing = executing;
        }
        let sight = Sight {
            robot: self.last.robot.as_ref(),
            world: self.last.world.as_ref(),
            gripper: self.last.gripper.as_ref(),
            status: self.last.status.as_ref(),
            episodes: &episodes,
        };
        let Acts {
            teleop,
            hand,
            reset,
        } = self.person.step(now_us, &sight);
        if let Some(r) = reset {
            self.lcm.publish(ch::SIM_RESET.name, &r)?;
        }
        if let Some(h) = hand {
            self.lcm.publish(ch::SIM_HAND.name, &h)?;
        }
        if let Some(t) = teleop {
            self.lcm.publish(ch::TELEOP.name, &t)?;
        }
        Ok(())
    }
}

/// Writes every message on the bus to an LCM log, stamped with simulated time.
struct Recorder {
    sub: Subscription,
    /// Every message also goes out here (e.g. udpm, for lcm-spy), when set.
    mirror: Option<Lcm>,
    writer: LogWriter<std::io::BufWriter<std::fs::File>>,
    events: u64,
}

impl Node for Recorder {
    fn name(&self) -> &str {
        "recorder"
    }

    /// Every channel: it taps the whole bus.
    fn ports(&self) -> Ports {
        Ports::new([".*"], std::iter::empty::<&str>())
    }

    fn period_us(&self) -> i64 {
        1000
    }

    fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
        while let Some(m) = self.sub.try_recv() {
            self.writer.write(now_us, &m.channel, &m.data)?;
            if let Some(mirror) = &self.mirror {
                mirror.publish_raw(&m.channel, &m.data)?;
            }
            self.events += 1;
        }
        Ok(())
    }
}

/// What `fluentpick demo` reports: the paper's Table I columns.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// The last demonstration's duration, and how many were given (more than one when the
    /// teacher started over at the round limit).
    pub demo_time_s: f64,
    pub demonstrations: usize,
    pub rounds: usize,
    pub feedback_time_s: f64,
    pub training_time_s: f64,
    pub exec_time_s: f64,
    pub speedup: f64,
    pub success_rate: f64,
}

impl Summary {
    /// The columns from the person's records: the last demonstration's time, how many
    /// demonstrations there were, and when the teaching ended.
    pub fn from_records(
        demo_time_s: f64,
        demonstrations: usize,
        teaching_end_s: f64,
        records: &[RoundRecord],
    ) -> Self {
        let teaching: Vec<&RoundRecord> = records.iter().filter(|r| !r.autonomous).collect();
        let autonomous: Vec<&RoundRecord> = records.iter().filter(|r| r.autonomous).collect();
        let exec_time_s = if autonomous.is_empty() {
            f64::NAN
        } else {
            autonomous.iter().map(|r| r.exec_time_s).sum::<f64>() / autonomous.len() as f64
        };
        let successes = autonomous
            .iter()
            .filter(|r| r.outcome == Outcome::Success)
            .count();
        Summary {
            demo_time_s,
            demonstrations,
            rounds: teaching.len(),
            // (+ 0.0: an empty sum is −0.0)
            feedback_time_s: teaching.iter().map(|r| r.feedback_s).sum::<f64>() + 0.0,
            training_time_s: teaching_end_s,
            exec_time_s,
            speedup: demo_time_s / exec_time_s,
            success_rate: if autonomous.is_empty() {
                0.0
            } else {
                successes as f64 / autonomous.len() as f64
            },
        }
    }
}

/// Everything `fluentpick demo` can be asked for.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    pub scenario: fluentpick_sim::Scenario,
    /// Replaces the scenario's seed (gripper delays) and the policy fit's seed.
    pub seed: Option<u64>,
    pub out_dir: PathBuf,
    /// Teaching rounds before giving up on the targets.
    pub max_rounds: usize,
    pub autonomous_runs: usize,
    /// Simulated time the whole flow may take.
    pub time_limit_s: f64,
    pub temperament: Temperament,
    /// The gripper scheduler's early close (off by default, to reproduce the paper).
    pub anticipation: bool,
    /// Republish every message on this LCM URL as well (for lcm-spy).
    pub mirror_url: Option<String>,
    /// Delivery faults on the demo's bus (every receiver's copies, the recorder's too): to see
    /// the system under a lossy network. None by default.
    pub bus_faults: fluentpick_lcm::Faults,
    /// Policies taught before (a policy directory): the attractor starts with them and the
    /// person only runs the autonomous executions, with no demonstration and no teaching.
    pub taught: Option<PathBuf>,
    /// With `taught`: the first execution starts where the robot stands (the scenario's start),
    /// not from the taught start: a perturbed start pose.
    pub stay_put: bool,
    /// With `taught`: correct the taught policies in teaching rounds first (adapting them to
    /// this scenario, Table II's "adp"), with the targets set by a demonstration of this many
    /// seconds (the one the policies were taught from).
    pub adapt_from_demo_s: Option<f64>,
    /// How the attractor takes corrections (default: its config's, γ with a bounded attractor).
    pub correction_style: Option<fluentpick_attractor::CorrectionStyle>,
    /// Simulated time the person teaches for at most (s): the next round after it is the
    /// first autonomous execution.
    pub teaching_budget_s: Option<f64>,
    /// The policy's stabilising term −α∇σ² (the uncertainty minimisation); off for the
    /// paper's ablation.
    pub stabilize: bool,
    /// Where the demonstration passed: the person guides a robot the status line shows
    /// uncertain there by hand, instead of the frame switcher stopping it (E4). None: they do
    /// not.
    pub guide_back: Option<crate::person::GuideBack>,
    /// The object frame stays here (m, base frame), untracked: the policy must be reshaped
    /// to an object that moved (E2). None: it follows the object.
    pub object_frame_at: Option<DVec3>,
}

impl DemoOptions {
    pub fn new(scenario: fluentpick_sim::Scenario, out_dir: impl Into<PathBuf>) -> Self {
        Self {
            scenario,
            seed: None,
            out_dir: out_dir.into(),
            max_rounds: 25,
            autonomous_runs: 10,
            time_limit_s: 1200.0,
            temperament: Temperament::default(),
            anticipation: false,
            mirror_url: None,
            bus_faults: fluentpick_lcm::Faults::default(),
            taught: None,
            stay_put: false,
            adapt_from_demo_s: None,
            correction_style: None,
            teaching_budget_s: None,
            stabilize: true,
            guide_back: None,
            object_frame_at: None,
        }
    }
}

#[derive(Debug, Clone)]
pub struct DemoReport {
    pub summary: Summary,
    /// How the autonomous executions took hold of the object (from the log).
    pub picks: crate::picks::PickSummary,
    pub records: Vec<RoundRecord>,
    pub log_path: PathBuf,
    pub policy_dir: PathBuf,
    pub pictures: Vec<PathBuf>,
    pub simulated_s: f64,
    /// Wall time of the lockstep loop alone (every node, including the policy fits; not the
    /// pictures).
    pub loop_wall_s: f64,
    pub log_events: u64,
}

/// How long the demonstration behind a directory of taught policies took, s: from the first
/// frame's taught start to the last frame's taught end, on the recording's clock (within the
/// 0.1 s of the training rate of the demonstration's own duration).
pub fn taught_demo_s(dir: &Path) -> anyhow::Result<f64> {
    let policies =
        fluentpick_attractor::store::load_policies(dir).context("loading the taught policies")?;
    anyhow::ensure!(
        !policies.is_empty(),
        "{}: holds no taught policies",
        dir.display()
    );
    let start = policies
        .values()
        .map(|p| p.taught_start_time())
        .fold(f64::INFINITY, f64::min);
    let end = policies
        .values()
        .map(|p| p.taught_end_time())
        .fold(f64::NEG_INFINITY, f64::max);
    anyhow::ensure!(
        end > start,
        "{}: the taught policies give no demonstration time ({start} to {end} s)",
        dir.display()
    );
    Ok(end - start)
}

/// The scene as the person sees it, from the scenario's first object and goal, with the hand
/// opening as the nodes configured by `c` open it.
pub fn scene_of(s: &fluentpick_sim::Scenario, c: &Configs) -> anyhow::Result<Scene> {
    let o = s
        .objects
        .first()
        .context("the scenario has no object to pick")?;
    Ok(Scene {
        object: DVec3::from_array(o.position),
        object_radius: o.diameter * 0.5,
        object_height: o.height,
        finger_length: s.hand.finger_length,
        open_width: open_width(s, c),
        goal: DVec3::from_array(s.goal.position),
        goal_half_extent: DVec3::from_array(s.goal.half_extent),
        start: s.start_position(),
    })
}

/// The nodes the demo runs besides its scripted teacher, in lockstep order.
pub const DEMO_NODES: [NodeKind; 4] = [
    NodeKind::FrankaShim,
    NodeKind::FrameSwitcher,
    NodeKind::Attractor,
    NodeKind::GripperScheduler,
];

/// The configuration of every node of a demo run: the shipped ones, on the scenario (with the
/// seed of `opts`), with the object and goal frames where the scenario puts them. Replay builds
/// a demo log's nodes from the same.
pub fn demo_configs(opts: &DemoOptions) -> anyhow::Result<Configs> {
    let mut scenario = opts.scenario.clone();
    if let Some(seed) = opts.seed {
        scenario.seed = seed;
    }
    let mut c = Configs::default();
    let scene = scene_of(&scenario, &c)?;
    c.attractor.policy_dir = opts.out_dir.join("policies");
    // Each demo teaches from nothing, whatever an earlier run left in its directory; one that
    // executes taught policies starts from them (copied into its directory).
    c.attractor.load_on_start = opts.taught.is_some();
    c.attractor.seed = scenario.seed;
    c.attractor.muds.stabilize = opts.stabilize;
    if let Some(style) = opts.correction_style {
        c.attractor.correction_style = style;
    }
    c.frame_switcher.object.position = scene.object.to_array();
    c.frame_switcher.goal.position = scene.goal.to_array();
    // The goal pose is set here already: no marker on GOAL_FRAME, so the demo's traffic (and the
    // fault draws of a lossy demo) is what it was before the simulator had one.
    c.shim.rates.goal_frame_hz = 0.0;
    c.gripper_scheduler.anticipation.enabled = opts.anticipation;
    if let Some(at) = opts.object_frame_at {
        c.frame_switcher.object.position = at.to_array();
        c.shim.rates.object_frame_hz = 0.0;
    }
    if opts.guide_back.is_some() {
        // The person watching takes the arm back where the policies are unsure; the switcher
        // need not stop the execution for them.
        c.frame_switcher.confidence.max_normalised_variance = 1.0;
    }
    teacher_fits_the_attractor(&opts.temperament, &c.attractor)?;
    hand_fits_the_nodes(&scenario, &c)?;
    hand_can_pick_the_object(&scenario, &c)?;
    scenario_within_the_envelope(&scenario, &c)?;
    c.scenario = Some(scenario);
    Ok(c)
}

/// How wide the hand opens in a demo: as wide as the gripper scheduler opens it, or as wide as
/// the scenario's hand goes if that is narrower.
fn open_width(s: &fluentpick_sim::Scenario, c: &Configs) -> f64 {
    s.hand.max_width.min(c.gripper_scheduler.open.width_m)
}

/// A hand that cannot open past where the gripper scheduler and the attractor tell an open
/// width from a closing one would never be seen open, and the flow would wait for it until its
/// time ran out. Refused, naming the keys.
fn hand_fits_the_nodes(s: &fluentpick_sim::Scenario, c: &Configs) -> anyhow::Result<()> {
    let open = open_width(s, c);
    let limits = [
        (
            "the gripper scheduler's open_above_m",
            c.gripper_scheduler.open_above_m,
        ),
        (
            "the attractor's close_threshold",
            c.attractor.close_threshold,
        ),
    ];
    for (key, limit) in limits {
        anyhow::ensure!(
            limit < open,
            "scenario {}: the hand opens to {open} m ([hand] max_width = {} m, the gripper \
             scheduler's [open] width_m = {} m), not past {key} = {limit} m: it would never be \
             seen open",
            s.name,
            s.hand.max_width,
            c.gripper_scheduler.open.width_m
        );
    }
    Ok(())
}

/// The object to pick (the scenario's first): one the open hand is not wider than where the
/// fingers hold it (squeezed as a grasp squeezes it) is never held between them, and one
/// heavier than the grasp's force holds up slips out however it is taught. Either would be
/// taught to the round limit for nothing: refused, naming the object and the keys.
fn hand_can_pick_the_object(s: &fluentpick_sim::Scenario, c: &Configs) -> anyhow::Result<()> {
    let Some(o) = s.objects.first() else {
        return Ok(());
    };
    let open = open_width(s, c);
    anyhow::ensure!(
        o.grasp_width() < open,
        "objects[0] ({}) is {:.3} m across where the fingers hold it (diameter {} m, squeeze \
         {}), not less than the open hand's {open} m (the least of [hand] max_width = {} m and \
         the gripper scheduler's [open] width_m = {} m): the fingers never close on it",
        o.name,
        o.grasp_width(),
        o.diameter,
        o.squeeze,
        s.hand.max_width,
        c.gripper_scheduler.open.width_m
    );
    let force = c.gripper_scheduler.grasp.force_n;
    anyhow::ensure!(
        o.held_with(force),
        "objects[0] ({}) weighs {} kg; the gripper scheduler's [grasp] force_n = {force} N with \
         its finger_friction = {} holds up at most {:.2} kg (2·μ·F/g): it slips out of every \
         grasp",
        o.name,
        o.mass,
        o.finger_friction,
        o.max_mass_held(force)
    );
    Ok(())
}

/// The start, the goal and where the object to pick stands must lie inside the franka shim's
/// safety envelope: the equilibrium never leaves its workspace box, so a goal beyond it is
/// taught to the round limit for nothing. Refused, naming the scenario's key and the
/// envelope's. (The object is checked along the table only: its base may rest at the box's
/// floor.)
fn scenario_within_the_envelope(s: &fluentpick_sim::Scenario, c: &Configs) -> anyhow::Result<()> {
    let e = &c.shim.envelope;
    let inside = |p: [f64; 3], axes: usize| {
        (0..axes).all(|k| (e.workspace_min[k]..=e.workspace_max[k]).contains(&p[k]))
    };
    let mut places = vec![
        ("robot.start_position", s.robot.start_position, 3),
        ("goal.position", s.goal.position, 3),
    ];
    if let Some(o) = s.objects.first() {
        places.push(("objects[0].position", o.position, 2));
    }
    for (key, p, axes) in places {
        anyhow::ensure!(
            inside(p, axes),
            "{key} = {p:?} is outside the franka shim's [envelope] workspace_min = {:?}, \
             workspace_max = {:?} (config/franka-shim.toml): the arm is never let there",
            e.workspace_min,
            e.workspace_max
        );
    }
    Ok(())
}

/// A teacher model whose idea of "short of the end" reaches past where the attractor counts
/// the end as reached would leave a robot resting between the two neither pushed on by the
/// person nor arrived: hands-off, it stands there until stopped. Refused before anything runs.
pub fn teacher_fits_the_attractor(
    teacher: &Temperament,
    attractor: &fluentpick_attractor::AttractorConfig,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        teacher.short_of_end < attractor.goal_tolerance_m,
        "teacher model: short_of_end = {} m must be under the attractor's goal_tolerance_m = {} m \
         (a robot resting between the two after letting go is neither pushed on nor arrived)",
        teacher.short_of_end,
        attractor.goal_tolerance_m
    );
    Ok(())
}

/// Runs the whole flow; `progress` is told about every judged round.
pub fn run_demo(
    opts: &DemoOptions,
    mut progress: impl FnMut(&RoundRecord),
) -> anyhow::Result<DemoReport> {
    std::fs::create_dir_all(&opts.out_dir)
        .with_context(|| format!("creating {}", opts.out_dir.display()))?;
    let configs = demo_configs(opts)?;
    let scenario = configs
        .scenario
        .clone()
        .context("the demo runs on its scenario")?;
    let scene = scene_of(&scenario, &configs)?;
    // The set-up beside its log, so a run on a generated scenario can be run again.
    let scenario_path = opts.out_dir.join("scenario.toml");
    std::fs::write(&scenario_path, scenario.to_toml_string())
        .with_context(|| format!("writing {}", scenario_path.display()))?;
    let f = &opts.bus_faults;
    let lcm = Lcm::new(&format!(
        "memq://?fault_drop={}&fault_dup={}&fault_reorder={}&fault_seed={}",
        f.drop, f.duplicate, f.reorder, f.seed
    ))?;
    let log_path = opts.out_dir.join("demo.lcmlog");
    let policy_dir = configs.attractor.policy_dir.clone();
    // Subscribe the recorder first so it sees every message, in publish order.
    let mut recorder = Recorder {
        // What was sent, whatever the faults did to the nodes' copies.
        sub: lcm.subscribe_unfaulted(".*", 1 << 20)?,
        mirror: opts.mirror_url.as_deref().map(Lcm::new).transpose()?,
        writer: LogWriter::create(&log_path)
            .with_context(|| format!("creating {}", log_path.display()))?,
        events: 0,
    };
    if let Some(from) = &opts.taught {
        fluentpick_attractor::store::copy_policy_files(from, &policy_dir).with_context(|| {
            format!(
                "copying the taught policies of {} to {}",
                from.display(),
                policy_dir.display()
            )
        })?;
    }
    let mut sys = System::wire(&DEMO_NODES, &configs, &lcm, Timing::Stepped)?;
    let person = match (&opts.taught, opts.adapt_from_demo_s) {
        (None, _) => Person::new(
            scene,
            opts.temperament.clone(),
            opts.max_rounds,
            opts.autonomous_runs,
        ),
        (Some(_), Some(demo_s)) => Person::adapting_taught(
            scene,
            opts.temperament.clone(),
            opts.max_rounds,
            opts.autonomous_runs,
            demo_s,
        ),
        (Some(_), None) => Person::executing_taught(
            scene,
            opts.temperament.clone(),
            opts.autonomous_runs,
            opts.stay_put,
        ),
    };
    let person = person
        .with_teaching_budget(opts.teaching_budget_s)
        .guiding_back_to(opts.guide_back)
        .shaking_from(scenario.seed);
    let mut person = PersonNode::new(person, &lcm)?;

    let attractor = |sys: &System| {
        sys.attractor
            .as_ref()
            .expect("the demo wires the attractor")
            .core()
            .policies()
            .clone()
    };
    let mut ls = Lockstep::new(0, 1000);
    let limit_us = (opts.time_limit_s * 1e6) as i64;
    let mut reported = 0;
    let mut teaching_end_us = None;
    let mut before = None;
    let mut done = false;
    let loop_started = std::time::Instant::now();
    while ls.now_us() < limit_us && !done {
        let mut nodes = sys.nodes();
        nodes.push(&mut person);
        nodes.push(&mut recorder);
        ls.tick(&mut nodes)?;
        let now = ls.now_us();
        let p = &person.person;
        if before.is_none() && p.demo_time_s() > 0.0 {
            before = Some(attractor(&sys));
        }
        for r in &p.records()[reported..] {
            progress(r);
            if !r.autonomous {
                teaching_end_us = Some(now);
            }
        }
        reported = p.records().len();
        done = p.finished();
    }
    let loop_wall_s = loop_started.elapsed().as_secs_f64();
    let rec = &mut recorder;
    rec.step(ls.now_us()).map_err(anyhow::Error::from_boxed)?;
    rec.writer.flush()?;
    anyhow::ensure!(
        done,
        "the teaching flow did not finish within {} s of simulated time",
        opts.time_limit_s
    );
    let p = &person.person;
    // The paper's "total time": from the start of the demonstration to the end of teaching.
    let teaching_end_s = match (&opts.taught, opts.adapt_from_demo_s) {
        // Nothing was taught here.
        (Some(_), None) => f64::NAN,
        _ => teaching_end_us.unwrap_or(ls.now_us()) as f64 * 1e-6,
    };
    let summary = Summary::from_records(
        p.demo_time_s(),
        p.demonstrations(),
        teaching_end_s,
        p.records(),
    );
    let after = attractor(&sys);
    let markers = [(scene.object, "object"), (scene.goal, "goal")];
    let pictures = crate::figures::render_fields(
        &opts.out_dir,
        &before.unwrap_or_default(),
        &after,
        &person.demo_path,
        person.exec_paths.last().map_or(&[][..], Vec::as_slice),
        &markers,
        sys.attractor.as_ref().expect("wired").core().style(),
    )?;
    let mut pictures = pictures;
    pictures.extend(crate::figures::render_rounds(
        &opts.out_dir,
        &person.demo_path,
        &person.exec_paths,
        p.records(),
        &markers,
    )?);
    // Read back from the log, as from a lab's: was each pick made on the move?
    let read = crate::picks::picks_in_log(&log_path, Default::default())?;
    if let Some(loss) = read.loss_text() {
        tracing::warn!("the run's own log: {loss}");
    }
    let autonomous = p.records().iter().filter(|r| r.autonomous).count();
    Ok(DemoReport {
        summary,
        picks: read.analysis.last_executions(autonomous),
        records: p.records().to_vec(),
        log_path,
        policy_dir,
        pictures,
        simulated_s: ls.now_us() as f64 * 1e-6,
        loop_wall_s,
        log_events: rec.events,
    })
}

/// Where the pictures go for a given output directory.
pub fn picture_stem(out_dir: &Path, frame: &str) -> PathBuf {
    out_dir.join(format!("field_{frame}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::person::{Outcome, RoundRecord};

    fn rec(round: i32, autonomous: bool, t: f64, fb: f64, outcome: Outcome) -> RoundRecord {
        RoundRecord {
            round,
            autonomous,
            trial: false,
            exec_time_s: t,
            feedback_s: fb,
            feedback_by_aspect_s: [fb, 0.0, 0.0],
            guided: false,
            outcome,
        }
    }

    #[test]
    fn the_summary_has_the_table_columns_and_their_values() {
        let records = [
            rec(1, false, 5.0, 1.0, Outcome::Success),
            rec(2, false, 3.0, 0.5, Outcome::Missed),
            rec(3, true, 2.0, 0.0, Outcome::Success),
            rec(4, true, 4.0, 0.0, Outcome::Toppled),
        ];
        let s = Summary::from_records(12.0, 2, 60.0, &records);
        assert_eq!(
            (
                s.rounds,
                s.feedback_time_s,
                s.exec_time_s,
                s.speedup,
                s.success_rate
            ),
            (2, 1.5, 3.0, 4.0, 0.5)
        );
        assert_eq!(s.demonstrations, 2);
        let json = serde_json::to_value(&s).unwrap();
        let mut keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "demo_time_s",
                "demonstrations",
                "exec_time_s",
                "feedback_time_s",
                "rounds",
                "speedup",
                "success_rate",
                "training_time_s"
            ]
        );
    }

    #[test]
    fn a_teacher_model_that_leaves_a_robot_short_of_an_unreached_end_is_refused() {
        let opts = |short_of_end: f64| {
            let mut o = DemoOptions::new(
                fluentpick_sim::Scenario::grocery(),
                Path::new("/nonexistent"),
            );
            o.temperament.short_of_end = short_of_end;
            o
        };
        let tolerance = fluentpick_attractor::AttractorConfig::default().goal_tolerance_m;
        assert!(demo_configs(&opts(0.5 * tolerance)).is_ok());
        let e = demo_configs(&opts(tolerance)).unwrap_err().to_string();
        assert!(
            e.contains("short_of_end") && e.contains("goal_tolerance_m"),
            "{e}"
        );
    }

    #[test]
    fn a_hand_that_cannot_open_past_the_nodes_open_threshold_is_refused() {
        let with_hand = |max_width: f64| {
            let mut scenario = fluentpick_sim::Scenario::grocery();
            scenario.hand.max_width = max_width;
            scenario.hand.start_width = max_width;
            DemoOptions::new(scenario, Path::new("/nonexistent"))
        };
        assert!(demo_configs(&with_hand(0.10)).is_ok());
        let e = demo_configs(&with_hand(0.07)).unwrap_err().to_string();
        assert!(e.contains("max_width") && e.contains("open_above_m"), "{e}");
    }
}
