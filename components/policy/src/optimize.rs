//! A small projected L-BFGS for box-constrained minimisation (a handful of variables).
//!
//! Each iteration fixes the variables sitting on a bound whose gradient points outward (the
//! active set), takes the L-BFGS two-loop direction in the free variables (its curvature pairs
//! kept across active-set changes, restricted to the free coordinates; steepest descent when
//! there are none or the direction is not a descent direction), and backtracks along the
//! projected path x(t) = clamp(x + t·d) with an Armijo test on the actual step. A steepest-descent
//! iteration first tries the far end of the projected path, where every moving variable sits on
//! its bound. It stops when the projected gradient vanishes or the objective stops changing. The
//! GP likelihood has few parameters and its optimum usually sits on a corner of the box, which
//! this reaches in one step from most starts.

/// Box bounds.
#[derive(Debug, Clone)]
pub struct Box {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
}

impl Box {
    fn clamp(&self, x: &mut [f64]) {
        for ((v, l), h) in x.iter_mut().zip(&self.lo).zip(&self.hi) {
            *v = v.clamp(*l, *h);
        }
    }
}

#[derive(Debug, Clone)]
pub struct Outcome {
    /// Best (f, x) seen, None if the objective was never finite.
    pub best: Option<(f64, Vec<f64>)>,
    pub evaluations: usize,
}

const MEMORY: usize = 8;
const MAX_ITER: usize = 200;
const PGTOL: f64 = 1e-9;
const FTOL: f64 = 1e-13;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimises `f` (returning value and gradient, or None where undefined) from `x0` within `bx`.
pub fn minimize<F>(mut f: F, x0: &[f64], bx: &Box) -> Outcome
where
    F: FnMut(&[f64]) -> Option<(f64, Vec<f64>)>,
{
    let n = x0.len();
    let mut x = x0.to_vec();
    bx.clamp(&mut x);
    let mut evaluations = 1;
    let Some((mut fx, mut g)) = f(&x) else {
        return Outcome {
            best: None,
            evaluations,
        };
    };
    let mut mem: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    for _ in 0..MAX_ITER {
        let free: Vec<bool> = (0..n)
            .map(|i| !((x[i] <= bx.lo[i] && g[i] > 0.0) || (x[i] >= bx.hi[i] && g[i] < 0.0)))
            .collect();
        let pg: f64 = (0..n)
            .filter(|&i| free[i])
            .map(|i| g[i].abs())
            .fold(0.0, f64::max);
        if pg <= PGTOL * fx.abs().max(1.0) {
            break;
        }
        // The curvature pairs stay valid for the coordinates that are still free: keep them
        // across active-set changes, restricted to the free coordinates.
        let dotf = |a: &[f64], b: &[f64]| -> f64 {
            (0..n).filter(|&i| free[i]).map(|i| a[i] * b[i]).sum()
        };
        let gm: Vec<f64> = (0..n).map(|i| if free[i] { g[i] } else { 0.0 }).collect();
        // Two-loop recursion.
        let mut q = gm.clone();
        let mut alphas = Vec::with_capacity(mem.len());
        for (s, y) in mem.iter().rev() {
            let sy = dotf(s, y);
            if sy <= 1e-16 * dotf(y, y).max(1e-300) {
                alphas.push(None);
                continue;
            }
            let a = dotf(s, &q) / sy;
            for i in 0..n {
                q[i] -= a * y[i];
            }
            alphas.push(Some((a, sy)));
        }
        let gamma = mem
            .iter()
            .rev()
            .zip(&alphas)
            .find_map(|((_, y), a)| a.map(|(_, sy)| sy / dotf(y, y)))
            .unwrap_or_else(|| 1.0 / gm.iter().map(|v| v.abs()).fold(1e-300, f64::max));
        for v in &mut q {
            *v *= gamma;
        }
        for ((s, y), a) in mem.iter().zip(alphas.iter().rev()) {
            if let Some((a, sy)) = a {
                let b = dotf(y, &q) / sy;
                for i in 0..n {
                    q[i] += s[i] * (a - b);
                }
            }
        }
        let mut dir: Vec<f64> = (0..n).map(|i| if free[i] { -q[i] } else { 0.0 }).collect();
        if mem.is_empty() || dot(&dir, &gm) >= 0.0 {
            mem.clear();
            let s = 1.0 / gm.iter().map(|v| v.abs()).fold(1e-300, f64::max);
            dir = gm.iter().map(|v| -v * s).collect();
        }
        // Without curvature information, first try the far end of the projected path (every
        // moving coordinate on its bound): the likelihood's optimum is usually such a corner.
        // If that fails the sufficient-decrease test, backtrack from the unit step as usual.
        let far = if mem.is_empty() {
            (0..n)
                .filter(|&i| dir[i] != 0.0)
                .map(|i| {
                    let b = if dir[i] > 0.0 { bx.hi[i] } else { bx.lo[i] };
                    (b - x[i]) / dir[i]
                })
                .fold(0.0, f64::max)
        } else {
            0.0
        };
        let trials = std::iter::once(far)
            .filter(|&t| t > 1.0)
            .chain(std::iter::successors(Some(1.0f64), |t| Some(t * 0.5)).take(40));
        let mut accepted = None;
        for t in trials {
            let mut xn: Vec<f64> = (0..n).map(|i| x[i] + t * dir[i]).collect();
            bx.clamp(&mut xn);
            let step: Vec<f64> = (0..n).map(|i| xn[i] - x[i]).collect();
            if step.iter().all(|s| *s == 0.0) {
                break;
            }
            evaluations += 1;
            if let Some((fnew, gnew)) = f(&xn)
                && fnew <= fx + 1e-4 * dot(&g, &step)
            {
                accepted = Some((xn, fnew, gnew, step));
                break;
            }
        }
        let Some((xn, fnew, gnew, s)) = accepted else {
            if mem.is_empty() {
                break;
            }
            mem.clear();
            continue;
        };
        let y: Vec<f64> = (0..n).map(|i| gnew[i] - g[i]).collect();
        let sy = dot(&s, &y);
        if sy > 1e-16 * dot(&y, &y).max(1e-300) {
            mem.push((s, y));
            if mem.len() > MEMORY {
                mem.remove(0);
            }
        }
        let df = fx - fnew;
        x = xn;
        fx = fnew;
        g = gnew;
        if df.abs() <= FTOL * fx.abs().max(1.0) {
            break;
        }
    }
    Outcome {
        best: Some((fx, x)),
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rosenbrock_inside_box() {
        let f = |x: &[f64]| {
            let (a, b) = (x[0], x[1]);
            Some((
                (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2),
                vec![
                    -2.0 * (1.0 - a) - 400.0 * a * (b - a * a),
                    200.0 * (b - a * a),
                ],
            ))
        };
        let bx = Box {
            lo: vec![-2.0, -2.0],
            hi: vec![2.0, 2.0],
        };
        let r = minimize(f, &[-1.2, 1.0], &bx);
        let (fx, x) = r.best.unwrap();
        assert!(fx < 1e-10, "{fx} at {x:?}");
    }

    #[test]
    fn optimum_on_a_bound() {
        // min (x-3)² + (y+1)² over [0,2]×[0,2] is (2, 0).
        let f = |x: &[f64]| {
            Some((
                (x[0] - 3.0).powi(2) + (x[1] + 1.0).powi(2),
                vec![2.0 * (x[0] - 3.0), 2.0 * (x[1] + 1.0)],
            ))
        };
        let bx = Box {
            lo: vec![0.0, 0.0],
            hi: vec![2.0, 2.0],
        };
        let (fx, x) = minimize(f, &[0.5, 1.5], &bx).best.unwrap();
        assert_eq!(x, vec![2.0, 0.0]);
        assert!((fx - 2.0).abs() < 1e-12);
    }
}
