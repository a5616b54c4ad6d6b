//! The shipped scenarios the experiments run on (compiled in from `config/scenarios/`, the one
//! place they are defined), and the held-out set generated from a seed.

use fluentpick_sim::Scenario;
use fluentpick_sim::scenario::DelayDistribution;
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

/// How far the held-out set moves things from the shipped grocery set-up (m).
#[derive(Debug, Clone, Copy)]
pub struct HeldOutRange {
    /// The object (and the start above and behind it) along x and y.
    pub object_xy: f64,
    /// The goal region along x and y.
    pub goal_xy: f64,
}

impl Default for HeldOutRange {
    fn default() -> Self {
        HeldOutRange {
            object_xy: 0.08,
            goal_xy: 0.08,
        }
    }
}

/// `n` scenarios the teacher was never tuned on, drawn from `seed`: the object and the goal
/// elsewhere on the table (the start keeps its place relative to the object, so the approach is
/// from the same side), an object of Table II's range of sizes and masses, and one of
/// [`delays`]. Each is validated as a scenario file would be.
pub fn held_out(
    n: usize,
    seed: u64,
    range: HeldOutRange,
) -> anyhow::Result<Vec<(String, Scenario)>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let objects: Vec<Scenario> = (0..TABLE2.len()).map(table2).collect::<Result<_, _>>()?;
    let delays = delays();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut s = grocery();
        let source = &objects[rng.gen_range(0..objects.len())];
        let mut object = source.objects[0].clone();
        let (dx, dy) = (
            rng.gen_range(-range.object_xy..=range.object_xy),
            rng.gen_range(-range.object_xy..=range.object_xy),
        );
        object.position[0] += dx;
        object.position[1] += dy;
        // Sizes and masses between the Table II objects'.
        object.diameter *= rng.gen_range(0.85..=1.15);
        object.mass = (object.mass * rng.gen_range(0.8..=1.2)).clamp(0.1, 0.9);
        s.robot.start_position[0] += dx;
        s.robot.start_position[1] += dy;
        s.goal.position[0] += rng.gen_range(-range.goal_xy..=range.goal_xy);
        s.goal.position[1] += rng.gen_range(-range.goal_xy..=range.goal_xy);
        let (delay_name, delay) = &delays[rng.gen_range(0..delays.len())];
        s.gripper_delay = delay.clone();
        s.seed = seed.wrapping_add(i as u64);
        s.name = format!("held-out-{i}");
        s.description = format!(
            "{} ({:.2} kg, {:.3} m) moved by ({dx:+.3}, {dy:+.3}) m; goal at ({:.3}, {:.3}); {delay_name}",
            source.objects[0].name,
            object.mass,
            object.diameter,
            s.goal.position[0],
            s.goal.position[1]
        );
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
            let o = &sa.objects[0];
            let taught = grocery().objects[0].position;
            assert!((o.position[0] - taught[0]).abs() <= 0.08 + 1e-12);
            assert!((0.1..=0.9).contains(&o.mass));
        }
        assert_ne!(
            a[0].1,
            held_out(1, 8, HeldOutRange::default()).unwrap()[0].1
        );
    }
}
