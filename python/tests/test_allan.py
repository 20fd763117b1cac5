"""The Allan variance from Python (docs/python.md#allan-variance): theory against closed forms,
data against the CLI's CSV, a fit of simulated gyro data, bad input, the example script."""

import _thread
import os
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import scipy.signal

import covprop
from covprop import _covprop

ROOT = pathlib.Path(__file__).resolve().parents[2]

WHITE_RRW = """name: white_rrw
blocks:
  - name: white
    type: white_noise
    q: {q_white}
  - name: rrw
    type: random_walk
    q: {q_rrw}
outputs:
  - name: gyro
    add: [white.y, rrw.y]
    units: rad/s
"""


def test_theory_equals_the_closed_forms():
    q_white, q_rrw = 4e-6, 1e-9
    m = covprop.load_model_string(WHITE_RRW.format(q_white=q_white, q_rrw=q_rrw))
    s = covprop.allan_theory(m, "gyro", tau_min=0.01, tau_max=1e4, points=31)
    assert s.status == "success" and s.stationary.all() and len(s.tau) == s.points == 31
    np.testing.assert_allclose(s.tau, np.logspace(-2, 4, 31), rtol=1e-13)
    # white noise q -> q / tau, rate random walk q -> q tau / 3, independent terms add
    np.testing.assert_allclose(s.avar, q_white / s.tau + q_rrw * s.tau / 3, rtol=1e-10, atol=0)
    np.testing.assert_array_equal(s.adev, np.sqrt(s.avar))
    white = covprop.allan_theory(m, "white.y", tau=[0.5, 2.0])
    np.testing.assert_allclose(white.avar, q_white / np.array([0.5, 2.0]), rtol=1e-10)
    rrw = covprop.allan_theory(m, "rrw.x", tau=[0.5, 2.0, 300.0])  # a state name
    np.testing.assert_allclose(rrw.avar, q_rrw * np.array([0.5, 2.0, 300.0]) / 3, rtol=1e-10)
    terms = [covprop.AllanTerm("white", [q_white]), covprop.AllanTerm("rrw", [q_rrw])]
    assert covprop.allan_model_variance(terms, 7.0) == pytest.approx(q_white / 7 + q_rrw * 7 / 3,
                                                                      rel=1e-14)


RAMP = """name: ramp
blocks:
  - {{name: r, type: random_ramp, q: {q}, sigma0: 1.0, sigma_rate0: {R}}}
outputs:
  - name: y
    add: [r.y]
"""


def test_theory_of_a_ramp_and_a_walking_slope():
    R = 0.01
    s = covprop.allan_theory(covprop.load_model_string(RAMP.format(q=0.0, R=R)), "y",
                             tau=[0.1, 3.0, 400.0])
    np.testing.assert_allclose(s.avar, R * R * np.array([0.1, 3.0, 400.0]) ** 2 / 2, rtol=1e-10)
    # A random walk of the slope: the Allan variance grows with t, no stationary value.
    walking = covprop.load_model_string(RAMP.format(q=1e-6, R=R))
    with pytest.raises(covprop.CovpropError, match="not-applicable") as e:
        covprop.allan_theory(walking, "y", tau=[1.0, 10.0])
    assert e.value.summary.status == "not-applicable"
    s = covprop.allan_theory(walking, "y", tau=[1.0, 10.0], check=False)
    assert s.status == "not-applicable" and not s.stationary.any() and np.isnan(s.avar).all()
    with pytest.raises(ValueError, match="nope"):
        covprop.allan_theory(walking, "nope", tau=[1.0])


def write_csv(path, t, y):
    with open(path, "w") as f:
        f.write("time," + ",".join(f"ax{k}" for k in range(y.shape[1])) + "\n")
        for row_t, row in zip(t, y):
            f.write(f"{row_t!r}," + ",".join(repr(float(v)) for v in row) + "\n")


def read_cli_csv(text):
    lines = text.strip().splitlines()
    return lines[0].split(","), np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])


def test_data_equals_the_cli_csv(cli, tmp_path):
    rng = np.random.default_rng(20)
    rate, n = 50.0, 20000
    y = np.column_stack([rng.standard_normal(n) * 0.01,
                         np.cumsum(rng.standard_normal(n)) * 1e-4 + rng.standard_normal(n) * 1e-3])
    t = np.arange(n) / rate
    path = tmp_path / "gyro.csv"
    write_csv(path, t, y)
    out = subprocess.run([cli, "allan", str(path), "--rate", str(rate), "--csv",
                          str(tmp_path / "a.csv")], check=True, capture_output=True, text=True)
    assert out.returncode == 0
    header, cli_rows = read_cli_csv((tmp_path / "a.csv").read_text())
    assert header[:6] == ["tau", "avar_ax0", "adev_ax0", "avar_lower_ax0", "avar_upper_ax0",
                          "edf_ax0"]
    from_file = covprop.allan_deviation(path, rate)
    from_array = covprop.allan_deviation(y, rate, names=["ax0", "ax1"])
    assert from_file.axis_names == from_array.axis_names == ["ax0", "ax1"]
    # The CSV's decimals (repr) read back to the same doubles: the same bits either way.
    for f in ("tau", "avar", "lower", "upper", "edf", "alpha"):
        np.testing.assert_array_equal(getattr(from_file, f), getattr(from_array, f), err_msg=f)
    # The tool prints 12 significant digits: equal to their rounding.
    r = from_array
    assert len(cli_rows) == r.points
    np.testing.assert_allclose(cli_rows[:, 0], r.tau, rtol=5e-12, atol=0)
    for a in range(2):
        cols = cli_rows[:, 1 + 5 * a: 6 + 5 * a]
        for k, field in enumerate([r.avar, r.adev, r.lower, r.upper, r.edf]):
            np.testing.assert_allclose(cols[:, k], field[a], rtol=5e-12, atol=0)


def test_float32_array_is_mapped_like_a_raw_file(cli, tmp_path):
    rng = np.random.default_rng(3)
    rate = 100.0
    y = (rng.standard_normal((30000, 3)) * [1e-3, 2e-3, 5e-4]).astype("<f4")
    path = tmp_path / "imu.f32"
    y.tofile(path)
    raw = covprop.allan_deviation(path, rate, raw_columns=3, columns=[0, 1, 2])
    mapped = covprop.allan_deviation(y, rate)
    assert _covprop._last_input() == (y.ctypes.data, 0)  # read in place, no copy
    np.testing.assert_array_equal(raw.avar, mapped.avar)
    np.testing.assert_array_equal(raw.edf, mapped.edf)
    # a column subset of a Fortran-ordered array is read in place as well, and a float64
    # array gives the same bits as float32 of the same values
    f = np.asfortranarray(y)
    sub = covprop.allan_deviation(f, rate, columns=[2, 0])
    assert _covprop._last_input() == (f.ctypes.data, 0) and sub.axis_names == ["col2", "col0"]
    np.testing.assert_array_equal(sub.avar, mapped.avar[[2, 0]])
    np.testing.assert_array_equal(covprop.allan_deviation(y.astype(float), rate).avar,
                                  mapped.avar)
    assert _covprop._last_input()[1] == 0
    # reversed strides, a misaligned buffer and int samples are converted once
    covprop.allan_deviation(y[::-1], rate)
    assert _covprop._last_input()[1] == 1
    odd = np.frombuffer(b"\0" + y.tobytes(), dtype="<f4", offset=1).reshape(y.shape)
    np.testing.assert_array_equal(covprop.allan_deviation(odd, rate).avar, mapped.avar)
    assert _covprop._last_input()[1] == 1
    covprop.allan_deviation(np.arange(100), rate)
    assert _covprop._last_input()[1] == 1
    out = subprocess.run([cli, "allan", str(path), "--rate", str(rate), "--raw-columns", "3",
                          "--columns", "0,1,2"], check=True, capture_output=True, text=True)
    _, rows = read_cli_csv(out.stdout)
    np.testing.assert_allclose(rows[:, 1], mapped.avar[0], rtol=5e-12, atol=0)


def test_one_axis_white_noise_is_q_over_tau():
    rng = np.random.default_rng(11)
    q, rate = 2.5e-5, 100.0
    y = rng.standard_normal(200000) * np.sqrt(q * rate)
    r = covprop.allan_deviation(y, rate, tau=[0.01, 0.1, 1.0, 10.0], confidence=0.95)
    assert r.axis_names == ["y"] and r.avar.shape == (1, 4)
    np.testing.assert_allclose(r.tau, [0.01, 0.1, 1.0, 10.0], rtol=1e-15)
    assert np.all((r.lower[0] < q / r.tau) & (q / r.tau < r.upper[0]))
    np.testing.assert_allclose(r.avar[0], q / r.tau, rtol=0.2)


def simulate_gyro(rng, n, rate, q_white, sigma_gm, tau_gm, q_rrw):
    """Rate samples: exact discrete white noise (the mean of white noise of PSD q over a
    sample: variance q rate), a stationary first-order Gauss-Markov bias and a rate random
    walk, sampled exactly at the sample times."""
    dt = 1.0 / rate
    white = rng.standard_normal(n) * np.sqrt(q_white * rate)
    phi = np.exp(-dt / tau_gm)
    w = rng.standard_normal(n) * sigma_gm * np.sqrt(1 - phi * phi)
    gm, _ = scipy.signal.lfilter([1.0], [1.0, -phi], w,
                                 zi=[phi * sigma_gm * rng.standard_normal()])
    rrw = np.cumsum(rng.standard_normal(n) * np.sqrt(q_rrw * dt))
    return white + gm + rrw


# ARW 0.1 deg/sqrt(h), a 5 deg/h Gauss-Markov bias of 100 s, RRW 10 deg/h/sqrt(h): the levels
# of the library's own recovery test (tests/test_allan_fit.cpp; 100-seed coverage in
# docs/allan.md#fit).
TRUTH = dict(q_white=8.46e-10, sigma_gm=2.4e-5, tau_gm=100.0, q_rrw=6.5e-13)


def test_fit_recovers_simulated_parameters():
    rng = np.random.default_rng(1)
    rate, n = 100.0, 3 * 3600 * 100
    y = simulate_gyro(rng, n, rate, **TRUTH)
    r = covprop.allan_deviation(y, rate)
    fit = covprop.allan_fit(r, "gyro")
    assert fit.status == "success" and [t.kind for t in fit.terms] == ["white", "gm", "rrw"]
    want = {"white.q": TRUTH["q_white"], "gm.sigma": TRUTH["sigma_gm"],
            "gm.tau_c": TRUTH["tau_gm"], "rrw.q": TRUTH["q_rrw"]}
    got = fit.intervals()
    assert list(got) == list(want) and not fit.warnings
    for name, value in want.items():
        lo, hi = got[name]
        assert lo <= fit.parameters[name] <= hi and lo <= value <= hi, (name, value, lo, hi)
    assert fit.parameters["white.q"] == pytest.approx(TRUTH["q_white"], rel=0.02)
    np.testing.assert_allclose(fit.avar, [covprop.allan_model_variance(fit.terms, t)
                                          for t in r.tau], rtol=1e-12)
    assert fit.dof == r.points - 4 and fit.reduced_chi2 == pytest.approx(fit.chi2 / fit.dof)
    # The fitted model file loads and its theory is the fitted curve.
    m = covprop.load_model_string(fit.model_yaml)
    s = covprop.allan_theory(m, "fitted_y", tau=r.tau)
    np.testing.assert_allclose(s.avar, fit.avar, rtol=1e-8)  # the file's 10 digits
    # Fitting from data computes the deviation first: the same fit.
    again = covprop.allan_fit(y, "gyro", rate=rate)
    assert again.parameters == fit.parameters


@pytest.mark.parametrize("call,message", [
    (lambda y: covprop.allan_deviation(y, 0.0), "rate must be a finite number > 0"),
    (lambda y: covprop.allan_deviation(y, -5.0), "rate must be a finite number > 0"),
    (lambda y: covprop.allan_deviation(np.where(np.arange(y.size) == 7, np.nan, y), 10.0),
     "sample 8 of axis y is not finite"),
    (lambda y: covprop.allan_deviation(y.reshape(10, 10, 10), 10.0), "got a 3-D array"),
    (lambda y: covprop.allan_deviation(y, 10.0, kind="angle"), "kind: unknown name 'angle'"),
    (lambda y: covprop.allan_deviation(y[:3], 10.0), "at least 4 samples"),
    (lambda y: covprop.allan_deviation(np.zeros((10, 7)), 10.0), "1 to 6 axes"),
    (lambda y: covprop.allan_deviation("/nonexistent.csv", 10.0), "cannot open"),
    (lambda y: covprop.allan_fit(covprop.allan_deviation(y, 10.0), "gyro,bogus"), "bogus"),
    (lambda y: covprop.allan_fit(covprop.allan_deviation(y, 10.0), "white", axis=3),
     "out of range"),
    (lambda y: covprop.allan_theory(covprop.load_model_string(
        WHITE_RRW.format(q_white=1, q_rrw=1)), "gyro", tau=[-1.0]), "tau"),
])
def test_bad_input_is_a_value_error(call, message):
    y = np.random.default_rng(1).standard_normal(1000)
    with pytest.raises(ValueError, match=message):
        call(y)


def test_example_script_runs(tmp_path):
    png = tmp_path / "allan.png"
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "python" / "allan_gyro.py"),
                          "--hours", "0.1", "--rate", "20", "--output", str(png)],
                         capture_output=True, text=True, env=os.environ, timeout=60)
    assert out.returncode == 0, out.stderr
    assert png.stat().st_size > 10000 and "white.q" in out.stdout


def test_ctrl_c_stops_the_theory_and_the_data():
    # The Allan loops poll the process-wide flag: the binding sets it on Ctrl-C and clears it.
    # Theory: 20000 tau of the 69-state model (about 110 s uninterrupted on an idle core,
    # checked per tau). Data: 8e7 samples of a zero-stride float32 view (read in place, no
    # memory; about 15 s uninterrupted, checked 16 times per run by the streaming engine).
    m = covprop.load_model(ROOT / "examples" / "models" / "ins69.yaml")
    y = np.broadcast_to(np.float32(1.0), (40_000_000, 1))
    for call in (lambda: covprop.allan_theory(m, m.state_names[0], points=20000, num_threads=1),
                 lambda: covprop.allan_deviation(y, 100.0, points_per_octave=64,
                                                 num_threads=1)):
        timer = threading.Timer(0.3, _thread.interrupt_main)  # what Ctrl-C does
        t0 = time.perf_counter()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            call()
        elapsed = time.perf_counter() - t0
        timer.join()
        assert elapsed < 10.0  # a small part of the uninterrupted run, even on a loaded machine
    # The flag was cleared: the next runs complete.
    assert covprop.allan_theory(m, m.state_names[0], points=3, check=False).status == \
        "not-applicable"  # (the INS's random walks of the rate's slope)
    assert covprop.allan_deviation(y[:1000], 100.0).status == "success"
