//! The shipped scenarios the experiments run on (compiled in from `config/scenarios/`, the one
//! place they are defined), and the held-out set generated from a seed.

use fluentpick_sim::Scenario;
use fluentpick_sim::scenario::{DelayDistribution, ObjectSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Table II's objects: (label, scenario file, its text). The first is the source object.
pub const TABLE2: [(&str, &str, &str); 4] = [
    (
        "rigid 250 g",
        "grocery.toml",
        include_str!("../../../config/scenarios/grocery.toml"),
    ),
    (
        "rigid 900 g",
        "table2-rigid-900g.toml",
        include_str!("../../../config/scenarios/table2-rigid-900g.toml"),
    ),
    (
        "flexible 100 g",
        "table2-flexible-100g.toml",
        include_str!("../../../config/scenarios/table2-flexible-100g.toml"),
    ),
    (
        "small deformable 250 g",
        "table2-small-deformable-250g.toml",
        include_str!("../../../config/scenarios/table2-small-deformable-250g.toml"),
    ),
];

/// One of [`TABLE2`]'s scenarios.
pub fn table2(index: usize) -> anyhow::Result<Scenario> {
    let (_, file, text) = TABLE2[index];
    Ok(Scenario::from_toml_str(text, file)?)
}

/// The grocery scenario (Table I, the source object).
pub fn grocery() -> Scenario {
    Scenario::grocery()
}

/// Gripper delays beside the paper's: (label, distribution).
pub fn delays() -> Vec<(&'static str, DelayDistribution)> {
    vec![
        ("paper: uniform 0.56–1.54 s", DelayDistribution::default()),
        (
            "truncated normal 0.93 ± 0.25 s",
            DelayDistribution::NormalTruncated {
                mean_s: 0.93,
                std_s: 0.25,
                min_s: 0.4,
                max_s: 1.6,
            },
        ),
        (
            "slower: uniform 1.0–2.0 s",
            DelayDistribution::Uniform {
                min_s: 1.0,
                max_s: 2.0,
            },
        ),
    ]
}

/// Where the held-out set puts things on the table (robot base frame; the table's top is
/// z = 0, x ∈ [0.2, 0.9], y ∈ [−0.6, 0.6] m).
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct HeldOutRange {
    /// The object's and the goal's horizontal distance from the robot's base, m: the Panda
    /// reaches about 0.85 m, and its own base takes the first 0.3 m.
    pub reach_m: [f64; 2],
    /// Their bearing from the base's x axis, either way, rad.
    pub bearing_rad: f64,
    /// The least horizontal distance between the object and the goal's centre, m: the shelf
    /// board does not stand over the object. The board stands on the table, all of it.
    pub separation_m: f64,
    /// The start: this far from the object horizontally, on any side (the demonstrating hand
    /// turns the fingers across the way in), as far from the base as the arm's reach allows ...
    pub start_distance_m: [f64; 2],
    pub start_reach_m: [f64; 2],
    /// ... at this height above the table, m (a range of one value is not drawn: the sets
    /// of one start distance and height stay the sets they were).
    pub start_height_m: [f64; 2],
}

impl Default for HeldOutRange {
    fn default() -> Self {
        HeldOutRange {
            reach_m: [0.4, 0.7],
            bearing_rad: 1.0,
            separation_m: 0.3,
            start_distance_m: [0.2, 0.2],
            start_reach_m: [0.3, 0.75],
            start_height_m: [0.25, 0.25],
        }
    }
}

impl HeldOutRange {
    /// Starts anywhere the arm reaches around the object: from right above it (the hand
    /// comes down beside it and in) to 60 cm away, 20–45 cm above the table.
    pub fn wide_starts() -> Self {
        HeldOutRange {
            start_distance_m: [0.0, 0.6],
            start_height_m: [0.2, 0.45],
            ..HeldOutRange::default()
        }
    }
}

impl HeldOutRange {
    /// Every bound finite and in order, naming the first that is not.
    fn check(&self) -> anyhow::Result<()> {
        let ordered =
            |[lo, hi]: [f64; 2]| lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi;
        anyhow::ensure!(ordered(self.reach_m), "held-out reach_m {:?}", self.reach_m);
        for (name, r) in [
            ("start_reach_m", self.start_reach_m),
            ("start_distance_m", self.start_distance_m),
            ("start_height_m", self.start_height_m),
        ] {
            anyhow::ensure!(ordered(r), "held-out {name} {r:?}");
        }
        for (name, v) in [
            ("bearing_rad", self.bearing_rad),
            ("separation_m", self.separation_m),
        ] {
            anyhow::ensure!(v.is_finite() && v >= 0.0, "held-out {name} = {v}");
        }
        Ok(())
    }

    /// The first of [`DRAW_TRIES`] points on the table within reach, at height `z`, that `ok`
    /// accepts.
    fn draw(
        &self,
        rng: &mut ChaCha8Rng,
        z: f64,
        what: &str,
        ok: impl Fn([f64; 3]) -> bool,
    ) -> anyhow::Result<[f64; 3]> {
        for _ in 0..DRAW_TRIES {
            let r = rng.gen_range(self.reach_m[0]..=self.reach_m[1]);
            let a = rng.gen_range(-self.bearing_rad..=self.bearing_rad);
            let p = [r * a.cos(), r * a.sin(), z];
            if ok(p) {
                return Ok(p);
            }
        }
        anyhow::bail!("no {what} within the held-out range {self:?} after {DRAW_TRIES} draws")
    }

    /// Where the robot starts, and from which bearing it sees the object: the first of
    /// [`DRAW_TRIES`] starts within the arm's reach, over the table, not over the shelf, and
    /// clear above the object when near it.
    fn start(
        &self,
        rng: &mut ChaCha8Rng,
        s: &Scenario,
        object: &ObjectSpec,
    ) -> anyhow::Result<([f64; 3], f64)> {
        let g = s.goal.position;
        let clear_of_goal = s.goal.half_extent[0].hypot(s.goal.half_extent[1]) + 0.05;
        let o = object.position;
        for _ in 0..DRAW_TRIES {
            let a = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
            let d = draw_within(rng, self.start_distance_m);
            let z = draw_within(rng, self.start_height_m);
            let p = [o[0] + d * a.cos(), o[1] + d * a.sin(), z];
            // Near the object the fingertips start clear above its top.
            let over_it = d < 0.5 * object.diameter + START_CLEARANCE_M;
            if over_it && z < o[2] + object.height + START_CLEARANCE_M {
                continue;
            }
            let reach = p[0].hypot(p[1]);
            let ok = (self.start_reach_m[0]..=self.start_reach_m[1]).contains(&reach)
                && s.table.covers(glam::DVec3::from_array(p))
                && (p[0] - g[0]).hypot(p[1] - g[1]) >= clear_of_goal;
            if ok {
                return Ok((p, a));
            }
        }
        anyhow::bail!("no start around the object at {o:?} within the held-out range {self:?}")
    }
}

/// How far a start near the object stays clear of it, m: the open fingers' half-width.
const START_CLEARANCE_M: f64 = 0.05;

/// Whether a value of `[lo, hi]` is drawn: a range of one value is that value.
fn is_drawn([lo, hi]: [f64; 2]) -> bool {
    lo < hi
}

/// A value of `[lo, hi]`; `lo` itself, with nothing drawn, when the range is one value.
fn draw_within(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    if is_drawn(range) {
        rng.gen_range(range[0]..=range[1])
    } else {
        range[0]
    }
}

/// Draws tried for a position before the range is judged impossible.
const DRAW_TRIES: usize = 256;

/// How much the held-out objects' diameters are scaled from their Table II source's.
const SIZE_SCALE: [f64; 2] = [0.85, 1.15];

/// The rectangle of half-sizes `half` around `p` lies on the table.
fn on_the_table(s: &Scenario, p: [f64; 3], half: [f64; 2]) -> bool {
    [[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]]
        .iter()
        .all(|[sx, sy]| {
            let corner = glam::DVec3::new(p[0] + sx * half[0], p[1] + sy * half[1], 0.0);
            s.table.covers(corner)
        })
}

/// `n` scenarios the teacher was never tuned on, drawn from `seed`: the object and the goal
/// anywhere within reach on the table, the start on any side of the object, an object of
/// Table II's range of sizes and masses, and one of [`delays`]. Each is validated as a
/// scenario file would be.
pub fn held_out(
    n: usize,
    seed: u64,
    range: HeldOutRange,
) -> anyhow::Result<Vec<(String, Scenario)>> {
    range.check()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let objects: Vec<Scenario> = (0..TABLE2.len()).map(table2).collect::<Result<_, _>>()?;
    let delays = delays();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut s = grocery();
        let source = &objects[rng.gen_range(0..objects.len())];
        let mut object = source.objects[0].clone();
        // All of it on the table, at the largest size it may be drawn at.
        let radius = 0.5 * object.diameter * SIZE_SCALE[1];
        object.position = range.draw(&mut rng, object.position[2], "object position", |p| {
            on_the_table(&s, p, [radius, radius])
        })?;
        // Sizes and masses between the Table II objects'.
        object.diameter *= rng.gen_range(SIZE_SCALE[0]..=SIZE_SCALE[1]);
        object.mass = (object.mass * rng.gen_range(0.8..=1.2)).clamp(0.1, 0.9);
        let h = s.goal.half_extent;
        let o = object.position;
        s.goal.position = range.draw(&mut rng, s.goal.position[2], "goal position", |g| {
            (g[0] - o[0]).hypot(g[1] - o[1]) >= range.separation_m
                && on_the_table(&s, g, [h[0], h[1]])
        })?;
        let (start, bearing) = range.start(&mut rng, &s, &object)?;
        s.robot.start_position = start;
        let (delay_name, delay) = &delays[rng.gen_range(0..delays.len())];
        s.gripper_delay = delay.clone();
        s.seed = seed.wrapping_add(i as u64);
        s.name = format!("held-out-{i}");
        s.description = format!(
            "{} ({:.2} kg, {:.3} m) at ({:.3}, {:.3}), approached from {:+.0}°; goal at ({:.3}, {:.3}); {delay_name}",
            source.objects[0].name,
            object.mass,
            object.diameter,
            object.position[0],
            object.position[1],
            bearing.to_degrees(),
            s.goal.position[0],
            s.goal.position[1]
        );
        if is_drawn(range.start_distance_m) || is_drawn(range.start_height_m) {
            let o = object.position;
            s.description += &format!(
                "; start {:.0} cm away, {:.0} cm up",
                100.0 * (start[0] - o[0]).hypot(start[1] - o[1]),
                100.0 * start[2]
            );
        }
        s.objects = vec![object];
        s.validate(&s.name)?;
        out.push((s.description.clone(), s));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_objects_parse_and_the_held_out_set_is_valid_and_reproducible() {
        for i in 0..TABLE2.len() {
            assert_eq!(table2(i).unwrap().objects.len(), 1);
        }
        let a = held_out(6, 7, HeldOutRange::default()).unwrap();
        let b = held_out(6, 7, HeldOutRange::default()).unwrap();
        assert_eq!(a.len(), 6);
        for ((da, sa), (db, sb)) in a.iter().zip(&b) {
            assert_eq!(da, db);
            assert_eq!(sa, sb);
            let (o, g) = (&sa.objects[0], &sa.goal.position);
            let reach = |p: [f64; 3]| p[0].hypot(p[1]);
            assert!((0.4 - 1e-12..=0.7 + 1e-12).contains(&reach(o.position)));
            assert!((0.4 - 1e-12..=0.7 + 1e-12).contains(&reach(*g)));
            assert!((o.position[0] - g[0]).hypot(o.position[1] - g[1]) >= 0.3);
            let start = sa.robot.start_position;
            let from_object = (start[0] - o.position[0]).hypot(start[1] - o.position[1]);
            assert!((from_object - 0.2).abs() < 1e-9, "{from_object}");
            assert_eq!(start[2], 0.25);
            assert!((0.1..=0.9).contains(&o.mass));
            let written = Scenario::from_toml_str(&sa.to_toml_string(), "written").unwrap();
            assert_eq!(&written, sa, "a generated scenario is written as a file");
        }
        // The start lies on every side of the object, not only toward the base.
        let set = held_out(40, 7, HeldOutRange::default()).unwrap();
        let mut quadrants = [false; 4];
        for (_, s) in &set {
            let (o, p) = (s.objects[0].position, s.robot.start_position);
            let bearing = (p[1] - o[1]).atan2(p[0] - o[0]);
            let q = ((bearing + std::f64::consts::PI) / std::f64::consts::FRAC_PI_2) as usize;
            quadrants[q.min(3)] = true;
        }
        assert_eq!(quadrants, [true; 4], "approached from every side");
        for (_, s) in &set {
            let (o, r) = (s.objects[0].position, 0.5 * s.objects[0].diameter);
            assert!(on_the_table(s, o, [r, r]), "{o:?} lies on the table");
        }
        // A range nothing can satisfy, or one out of order, is an error, not an endless draw.
        let tight = HeldOutRange {
            reach_m: [0.4, 0.45],
            bearing_rad: 0.1,
            ..HeldOutRange::default()
        };
        assert!(
            held_out(1, 7, tight).is_err(),
            "goal 30 cm from the object in a 5 cm sector"
        );
        // Wide starts: anywhere from right above the object (clear of its top) to 60 cm away.
        let wide = held_out(40, 7, HeldOutRange::wide_starts()).unwrap();
        let (mut near, mut far) = (false, false);
        for (d, s) in &wide {
            let (o, p) = (&s.objects[0], s.robot.start_position);
            let from_object = (p[0] - o.position[0]).hypot(p[1] - o.position[1]);
            assert!((0.0..=0.6 + 1e-9).contains(&from_object), "{from_object}");
            assert!((0.2..=0.45).contains(&p[2]), "{}", p[2]);
            if from_object < 0.5 * o.diameter + START_CLEARANCE_M {
                assert!(
                    p[2] >= o.height + START_CLEARANCE_M,
                    "{d}: starts inside the object"
                );
                near = true;
            }
            far |= from_object > 0.4;
            assert!(d.contains("cm away"), "{d}");
        }
        assert!(near && far, "starts above the object and far from it");
        let reversed = HeldOutRange {
            reach_m: [0.7, 0.4],
            ..HeldOutRange::default()
        };
        let why = held_out(1, 7, reversed).unwrap_err().to_string();
        assert!(why.contains("reach_m"), "{why}");
        assert_ne!(
            a[0].1,
            held_out(1, 8, HeldOutRange::default()).unwrap()[0].1
        );
    }
}
