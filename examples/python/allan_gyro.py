#!/usr/bin/env python3
"""Fitted versus measured Allan deviation of a simulated tactical gyro (docs/allan.md).

Simulates 3 h of 100 Hz rate samples of one gyro axis, computes the overlapping Allan deviation
with covprop, fits the `gyro` preset (white + Gauss-Markov + rate random walk) and draws, on one
log-log plot, the measured deviation with its confidence band, the fitted model's curve and the
true model's exact theoretical curve (covprop.allan_theory of the true parameters). Prints the
fitted parameters against the truth, with their profile-likelihood intervals.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/allan_gyro.py \\
        [--hours 3] [--rate 100] [--seed 1] [--output docs/allan-fit-gyro.png]

The true gyro, in datasheet units (SI in parentheses, the model-file keys):
  angle random walk   ARW 0.1 deg/sqrt(h)      (white noise PSD q = 8.46e-10 (rad/s)^2 s)
  bias instability    5 deg/h Gauss-Markov sigma, correlation time 100 s
                      (sigma = 2.4e-5 rad/s, tau = 100 s)
  rate random walk    RRW 10 deg/h/sqrt(h)     (q = 6.5e-13 (rad/s)^2 / s)
Sampling is exact: the white part of each sample is the mean of the white noise over the
sample (variance q * rate), the Gauss-Markov bias and the random walk are their exact discrete
recursions at the sample times.
"""

import argparse
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.signal  # noqa: E402

import covprop  # noqa: E402

DEG = math.pi / 180.0
ARW_DEG_PER_SQRT_H = 0.1
BIAS_DEG_PER_H, TAU_GM_S = 5.0, 100.0
RRW_DEG_PER_H_PER_SQRT_H = 10.0

TRUTH = {
    "white.q": (ARW_DEG_PER_SQRT_H * DEG / 60.0) ** 2,          # (rad/s)^2 s
    "gm.sigma": BIAS_DEG_PER_H * DEG / 3600.0,                   # rad/s
    "gm.tau_c": TAU_GM_S,                                        # s
    "rrw.q": (RRW_DEG_PER_H_PER_SQRT_H * DEG / 3600.0) ** 2 / 3600.0,  # (rad/s)^2 / s
}

TRUE_MODEL = """name: true_gyro
blocks:
  - {{name: white, type: white_noise, q: {q_white!r}}}
  - {{name: gm, type: gauss_markov, sigma: {sigma!r}, tau: {tau!r}}}
  - {{name: rrw, type: random_walk, q: {q_rrw!r}}}
outputs:
  - name: gyro
    add: [white.y, gm.y, rrw.y]
    units: rad/s
"""


def simulate(rng, n, rate):
    """n rate samples [rad/s] of the true gyro at `rate` Hz."""
    dt = 1.0 / rate
    white = rng.standard_normal(n) * math.sqrt(TRUTH["white.q"] * rate)
    phi = math.exp(-dt / TRUTH["gm.tau_c"])
    sigma = TRUTH["gm.sigma"]
    w = rng.standard_normal(n) * sigma * math.sqrt(1.0 - phi * phi)
    gm, _ = scipy.signal.lfilter([1.0], [1.0, -phi], w, zi=[phi * sigma * rng.standard_normal()])
    rrw = np.cumsum(rng.standard_normal(n) * math.sqrt(TRUTH["rrw.q"] * dt))
    return white + gm + rrw


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=100.0, help="Hz")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--output", default="docs/allan-fit-gyro.png")
    a = ap.parse_args()

    y = simulate(np.random.default_rng(a.seed), int(round(a.hours * 3600 * a.rate)), a.rate)
    data = covprop.allan_deviation(y, a.rate, names=["gyro"])
    fit = covprop.allan_fit(data, "gyro", check=False)
    fine = covprop.log_tau_grid(data.tau[0], data.tau[-1], 200)
    true_model = covprop.load_model_string(TRUE_MODEL.format(
        q_white=TRUTH["white.q"], sigma=TRUTH["gm.sigma"], tau=TRUTH["gm.tau_c"],
        q_rrw=TRUTH["rrw.q"]), "true_gyro")
    truth = covprop.allan_theory(true_model, "gyro", tau=fine)
    fitted = covprop.allan_theory(covprop.load_model_string(fit.model_yaml, "fitted"),
                                  "fitted_gyro", tau=fine)

    print(f"{a.hours:g} h at {a.rate:g} Hz, {data.samples} samples, seed {a.seed}; "
          f"fit {fit.status}, reduced chi2 {fit.reduced_chi2:.3f}, "
          f"{100 * fit.inside_fraction:.0f} % of the points inside their band")
    print(f"{'parameter':<10} {'truth':>11} {'fitted':>11} {'± std':>10}   "
          f"interval (z = {fit.interval_z:g})   truth inside")
    intervals = fit.intervals()
    for name, value in fit.parameters.items():
        lo, hi = intervals[name]
        t = fit.terms[["white", "gm", "rrw"].index(name.split(".")[0])]
        sd = t.uncertainty[1 if name == "gm.tau_c" else 0]
        inside = "yes" if lo <= TRUTH[name] <= hi else "NO"
        print(f"{name:<10} {TRUTH[name]:11.4g} {value:11.4g} {sd:10.3g}   "
              f"[{lo:.4g}, {hi:.4g}]   {inside}")
    for w in fit.warnings:
        print("warning:", w)

    to_deg_h = 3600.0 / DEG  # rad/s -> deg/h
    fig, ax = plt.subplots(figsize=(7.5, 5.2), dpi=100)
    ax.fill_between(data.tau, data.adev_lower[0] * to_deg_h, data.adev_upper[0] * to_deg_h,
                    color="tab:blue", alpha=0.25, label="68.3 % confidence band")
    ax.loglog(data.tau, data.adev[0] * to_deg_h, "o", color="tab:blue", ms=4,
              label="measured (overlapping)")
    ax.loglog(fine, fitted.adev * to_deg_h, "-", color="tab:red", lw=1.8, label="fitted model")
    ax.loglog(fine, truth.adev * to_deg_h, "--", color="black", lw=1.2,
              label="true model (theory)")
    ax.set_xlabel("averaging time τ [s]")
    ax.set_ylabel("Allan deviation [deg/h]")
    ax.set_title(f"Simulated tactical gyro, {a.hours:g} h at {a.rate:g} Hz: fit of white + GM + RRW")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(a.output, dpi=100)
    print("wrote", a.output)


if __name__ == "__main__":
    main()
