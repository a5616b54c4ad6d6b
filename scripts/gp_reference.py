#!/usr/bin/env python3
"""scikit-learn reference for fluentpick's Gaussian processes.

Two jobs:

  gp_reference.py fixtures OUTDIR
      Writes CSV data sets and scikit-learn's answers (JSON) that the Rust agreement tests in
      components/policy compare against: the log marginal likelihood, predictive mean and
      variance for fixed hyper-parameters, and the optimised log marginal likelihood with the
      authors' bounds and 20 restarts.

  gp_reference.py bench [--points N ...] [--json] [--repeat R]
      Times the scikit-learn equivalent of one MUDS control step (the delta-x GP's mean, variance
      and variance gradient, the gamma GP, and minimum-uncertainty inference of the width and
      orientation GPs) and the hyper-parameter fit with 20 restarts, on the same deterministic
      data set as `fluentpick bench policy` (see bench_dataset; the Rust twin is in
      components/policy/src/bench_data.rs).

Kernel everywhere: C(sigma_f2) * RBF(lengthscales) + White(noise), zero mean, alpha = 1e-10
(the jitter), normalize_y = False.
"""

import argparse
import json
import math
import os
import sys
import time
import warnings

import numpy as np
from scipy.linalg import cho_solve
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from sklearn.exceptions import ConvergenceWarning

SIGMA_F2_BOUNDS = (5e-4, 0.04)
LENGTHSCALE_BOUNDS = (0.025, 0.1)
NOISE_BOUNDS = (1e-4, 5e-4)
JITTER = 1e-10


def make_kernel(sigma_f2, lengthscales, noise, fixed=False):
    if fixed:
        return (ConstantKernel(sigma_f2, "fixed") * RBF(lengthscales, "fixed")
                + WhiteKernel(noise, "fixed"))
    return (ConstantKernel(sigma_f2, SIGMA_F2_BOUNDS) * RBF(lengthscales, LENGTHSCALE_BOUNDS)
            + WhiteKernel(noise, NOISE_BOUNDS))


def kernel_params(kernel):
    return {
        "sigma_f2": float(kernel.k1.k1.constant_value),
        "lengthscales": [float(v) for v in np.atleast_1d(kernel.k1.k2.length_scale)],
        "noise": float(kernel.k2.noise_level),
    }


def write_csv(path, x, y=None):
    cols = [f"x{i}" for i in range(x.shape[1])]
    data = x
    if y is not None:
        cols += [f"y{i}" for i in range(y.shape[1])]
        data = np.hstack([x, y])
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for row in data:
            f.write(",".join(repr(float(v)) for v in row) + "\n")


def demo_like(rng, n):
    """A noisy pick-and-place-like curve with delta-x labels (0.2 s ahead at 10 Hz)."""
    s = np.linspace(0.0, 1.0, n)
    x = np.stack([0.4 + 0.3 * s, -0.2 + 0.5 * s + 0.05 * np.sin(2 * np.pi * s),
                  0.3 - 0.25 * np.sin(np.pi * s)], axis=1)
    x += rng.normal(0.0, 0.002, x.shape)
    idx = np.minimum(np.arange(n) + 2, n - 1)
    return x, x[idx] - x


def fixtures(outdir):
    os.makedirs(outdir, exist_ok=True)
    rng = np.random.default_rng(7)
    cases = []
    # 1. demo-like trajectory, 3 outputs
    x, y = demo_like(rng, 60)
    cases.append(("demo", x, y, 0.01, [0.1, 0.1, 0.1], 2.5e-4))
    # 2. random 3-D cloud, 2 outputs, unequal length-scales
    x = rng.uniform(-0.1, 0.1, (45, 3))
    y = np.stack([0.02 * np.sin(30 * x[:, 0]) + 0.01 * x[:, 1], 0.01 * np.cos(20 * x[:, 2])], 1)
    y += rng.normal(0, 0.003, y.shape)
    cases.append(("cloud", x, y, 0.004, [0.05, 0.08, 0.03], 3e-4))
    # 3. 1-D input, 1 output
    x = np.sort(rng.uniform(0.0, 0.5, (30, 1)), axis=0)
    y = 0.05 * np.sin(12 * x) + rng.normal(0, 0.01, x.shape)
    cases.append(("line", x, y, 0.02, [0.06], 1.5e-4))

    index = []
    for name, x, y, sf2, ls, noise in cases:
        q = x[rng.integers(0, len(x), 8)] + rng.normal(0, 0.03, (8, x.shape[1]))
        q = np.vstack([q, x[:2], x.mean(0, keepdims=True) + 1.0])  # on data and far away
        write_csv(os.path.join(outdir, f"{name}_train.csv"), x, y)
        write_csv(os.path.join(outdir, f"{name}_query.csv"), q)

        fixed = GaussianProcessRegressor(make_kernel(sf2, ls, noise, True), alpha=JITTER,
                                         optimizer=None).fit(x, y)
        mean, std = fixed.predict(q, return_std=True)
        var = std ** 2
        if var.ndim == 2:
            var = var[:, 0]
        fixed_out = {
            **kernel_params(fixed.kernel_),
            "log_marginal_likelihood": float(fixed.log_marginal_likelihood_value_),
            "mean": np.atleast_2d(mean.reshape(len(q), -1)).tolist(),
            "variance": var.tolist(),
        }

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            opt = GaussianProcessRegressor(make_kernel(sf2, ls, noise), alpha=JITTER,
                                           n_restarts_optimizer=20, random_state=0).fit(x, y)
        opt_out = {
            **kernel_params(opt.kernel_),
            "log_marginal_likelihood": float(opt.log_marginal_likelihood_value_),
        }
        out = {"name": name, "fixed": fixed_out, "optimized": opt_out,
               "bounds": {"sigma_f2": SIGMA_F2_BOUNDS, "lengthscale": LENGTHSCALE_BOUNDS,
                          "noise": NOISE_BOUNDS}}
        with open(os.path.join(outdir, f"{name}_expected.json"), "w") as f:
            json.dump(out, f, indent=1)
        index.append(name)
    with open(os.path.join(outdir, "index.json"), "w") as f:
        json.dump(index, f)


# ---------------------------------------------------------------- benchmark data (Rust twin!)

def bench_dataset(n):
    """Deterministic demonstrations (no RNG, so Rust reproduces them bit for bit in spirit):
    ceil(n/110) passes of a pick-and-place curve of 110 samples, each shifted a little, cut to n.
    Returns inputs X (n x 3), delta-x labels (n x 3), width labels (n), orientation sin/cos
    labels (n x 6) and query points (64 x 3)."""
    per = 110
    xs, dxs, ws, oris = [], [], [], []
    demo = 0
    while sum(len(a) for a in xs) < n:
        s = np.arange(per) / (per - 1)
        off = 0.01 * np.array([math.sin(1.3 * demo), math.cos(0.7 * demo), math.sin(0.4 * demo)])
        x = np.stack([0.4 + 0.3 * s, -0.2 + 0.5 * s + 0.05 * np.sin(2 * np.pi * s),
                      0.3 - 0.25 * np.sin(np.pi * s)], axis=1) + off
        idx = np.minimum(np.arange(per) + 2, per - 1)
        xs.append(x)
        dxs.append(x[idx] - x)
        ws.append(np.where((s > 0.45) & (s < 0.9), 0.0, 0.08))
        yaw = 0.8 * s - 0.4
        ang = np.stack([np.full(per, math.pi), np.zeros(per), yaw], 1)
        oris.append(np.hstack([np.sin(ang), np.cos(ang)]))
        demo += 1
    x = np.vstack(xs)[:n]
    dx = np.vstack(dxs)[:n]
    w = np.concatenate(ws)[:n]
    ori = np.vstack(oris)[:n]
    qs = np.arange(64) / 63.0
    q = np.stack([0.4 + 0.3 * qs + 0.01 * np.sin(11 * qs),
                  -0.2 + 0.5 * qs + 0.05 * np.sin(2 * np.pi * qs),
                  0.3 - 0.25 * np.sin(np.pi * qs) + 0.01 * np.cos(7 * qs)], 1)
    return x, dx, w, ori, q


class SklearnMuds:
    """The scikit-learn equivalent of one fluentpick MUDS control step."""

    def __init__(self, x, dx, w, ori):
        k = make_kernel(0.01, [0.1, 0.1, 0.1], 2.5e-4, fixed=True)
        self.x = x
        self.lengthscales = np.array([0.1, 0.1, 0.1])
        self.gp_dx = GaussianProcessRegressor(k, alpha=JITTER, optimizer=None).fit(x, dx)
        self.gp_gamma = GaussianProcessRegressor(k, alpha=JITTER, optimizer=None).fit(
            x, np.ones(len(x)))
        self.gp_w = GaussianProcessRegressor(k, alpha=JITTER, optimizer=None).fit(x, w)
        self.gp_ori = GaussianProcessRegressor(k, alpha=JITTER, optimizer=None).fit(x, ori)

    def step(self, q):
        q = q.reshape(1, -1)
        mean, std = self.gp_dx.predict(q, return_std=True)
        kstar = self.gp_dx.kernel_.k1(q, self.x)[0]
        v = cho_solve((self.gp_dx.L_, True), kstar)
        dk = kstar[:, None] * (self.x - q) / self.lengthscales ** 2
        grad = -2.0 * dk.T @ v
        gamma = self.gp_gamma.predict(q)
        j = int(np.argmax(kstar))
        xj = self.x[j:j + 1]
        width = self.gp_w.predict(xj)
        ori = self.gp_ori.predict(xj)
        ang = np.arctan2(ori[0, :3], ori[0, 3:])
        return mean, std, grad, gamma, width, ang


def bench(points, as_json, repeat):
    for n in points:
        x, dx, w, ori, q = bench_dataset(n)
        muds = SklearnMuds(x, dx, w, ori)
        for p in q[:8]:
            muds.step(p)
        times = []
        for r in range(repeat):
            t0 = time.perf_counter_ns()
            for p in q:
                muds.step(p)
            times.append((time.perf_counter_ns() - t0) / len(q))
        step_ns = float(np.median(times))
        fit_times, lml = [], None
        fit_runs = 3 if n <= 300 else 1
        if n <= 1000:
            for r in range(fit_runs):
                t0 = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    gp = GaussianProcessRegressor(make_kernel(0.01, [0.1, 0.1, 0.1], 2.5e-4),
                                                  alpha=JITTER, n_restarts_optimizer=20,
                                                  random_state=r).fit(x, dx)
                fit_times.append((time.perf_counter() - t0) * 1e3)
                lml = float(gp.log_marginal_likelihood_value_)
        fit_ms = float(np.median(fit_times)) if fit_times else None
        row = {"points": n, "step_ns": step_ns, "fit_ms": fit_ms, "lml": lml}
        if as_json:
            print(json.dumps(row))
        else:
            fit = f"{fit_ms:10.1f} ms" if fit_ms is not None else "   (skipped)"
            print(f"N={n:5d}  step {step_ns / 1e3:9.1f} us   fit(20 restarts) {fit}   lml {lml}")
        sys.stdout.flush()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fixtures")
    f.add_argument("outdir")
    b = sub.add_parser("bench")
    b.add_argument("--points", type=int, nargs="+", default=[110, 300, 1000, 2000])
    b.add_argument("--json", action="store_true")
    b.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    if a.cmd == "fixtures":
        fixtures(a.outdir)
    else:
        bench(a.points, a.json, a.repeat)


if __name__ == "__main__":
    main()
