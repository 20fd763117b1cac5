"""The package gives what the command-line tool gives on the bundled examples (the tool runs
through subprocess with --json; its matrices are read back with scipy.io.mmread)."""

import csv
import json
import subprocess

import numpy as np
import pytest
import scipy.io
import scipy.sparse

import covprop


def run(cli, *args):
    out = subprocess.run([cli, *map(str, args)], check=True, capture_output=True, text=True)
    return out.stdout


def dense(path):
    """A Matrix Market file as a NumPy array (coordinate files come back sparse)."""
    m = scipy.io.mmread(str(path))
    return m.toarray() if scipy.sparse.issparse(m) else np.asarray(m)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


@pytest.mark.parametrize("kind,a,q", [("continuous", "resonator_F", "resonator_Q"),
                                      ("discrete", "resonator_Phi", "resonator_Qd")])
def test_lyap_equals_cli(cli, root, tmp_path, kind, a, q):
    A = root / "examples" / "data" / f"{a}.mtx"
    Q = root / "examples" / "data" / f"{q}.mtx"
    j = json.loads(run(cli, "lyap", kind, A, Q, "-o", tmp_path / "P.mtx", "--json"))
    P_cli = np.asarray(scipy.io.mmread(str(tmp_path / "P.mtx")))
    P, s = covprop.lyap(kind, dense(A), dense(Q))
    np.testing.assert_array_equal(P, P_cli)  # 17 digits in the file: every double reads back
    for key in ["n", "kind", "method", "status", "message", "relative_residual", "iterations",
                "refinement_steps", "warnings", "stable", "is_covariance", "symmetric_q",
                "generalized"]:
        assert getattr(s, key) == j[key], key
    np.testing.assert_allclose(P, np.diag([0.092821782178217822, 0.375]), rtol=1e-14,
                               atol=1e-16)


def test_analyze_equals_cli(cli, root, tmp_path):
    model = root / "examples" / "models" / "ins69_gnss.yaml"
    j = json.loads(run(cli, "analyze", model, "--duration", 100, "--dt", 0.01, "--csv",
                       tmp_path / "s.csv", "--json", "--no-progress"))
    r = covprop.analyze(str(model), duration=100.0, dt=0.01)
    header, rows = read_csv(tmp_path / "s.csv")
    assert header[2:] == r.state_names and len(rows) == len(r.times) == j["records"]
    data = np.array([[float(x) for x in row] for row in rows])
    np.testing.assert_array_equal(data[:, 0], r.times)
    kinds = {0: "propagated", 1: "predicted", 2: "updated"}
    assert [kinds[int(c)] for c in data[:, 1]] == r.record_kinds
    np.testing.assert_allclose(r.sigma, data[:, 2:], rtol=1e-9, atol=0)  # %.10g in the CSV
    s = r.summary
    assert (s.steps, s.dt, s.duration, s.discretizations, s.method) == \
        (j["steps"], j["dt"], j["duration"], j["discretizations"], j["method"])
    assert s.updates == j["updates"] and s.apply_updates == j["apply_updates"]
    for name, sigma in j["final_sigma"].items():
        assert r.final_sigma[name] == pytest.approx(sigma, rel=1e-15)


def test_steady_equals_cli(cli, root, tmp_path):
    model = root / "examples" / "models" / "gm_sensor_bank.yaml"
    j = json.loads(run(cli, "steady", model, "--json", "-o", tmp_path / "P.mtx"))
    s = covprop.steady_state(str(model))
    np.testing.assert_array_equal(s.P, np.asarray(scipy.io.mmread(str(tmp_path / "P.mtx"))))
    assert (s.method, s.complete, s.kind, s.relative_residual) == \
        (j["method"], j["complete"], j["kind"], j["relative_residual"])
    assert [x["sigma"] for x in j["states"]] == list(s.sigma)


def test_psd_equals_cli(cli, root, tmp_path):
    model = root / "examples" / "models" / "gauss_markov.yaml"
    run(cli, "psd", model, "--csv", tmp_path / "p.csv", "--points", 50)
    header, rows = read_csv(tmp_path / "p.csv")
    assert header == ["omega", "psd", "tau", "autocorrelation"]
    data = np.array([[float(x) for x in row] for row in rows])
    s = covprop.psd(str(model), points=50)
    for k, field in enumerate(header):
        np.testing.assert_allclose(getattr(s, field), data[:, k], rtol=1e-11, atol=0)
    # Gauss-Markov closed form: ψ(0) = σ² (50 µg)
    assert s.autocorrelation[0] == pytest.approx((50e-6 * 9.80665) ** 2, rel=1e-12)


def test_simulate_equals_cli(cli, root, tmp_path):
    model = root / "examples" / "models" / "gauss_markov.yaml"
    run(cli, "simulate", model, "--runs", 40, "--duration", 10, "--dt", 0.1, "--seed", 7,
        "--csv", tmp_path / "s.csv")
    header, rows = read_csv(tmp_path / "s.csv")
    r = covprop.simulate(str(model), runs=40, duration=10.0, dt=0.1, seed=7)
    col = {name: k for k, name in enumerate(header)}
    assert len(rows) == len(r.times)
    np.testing.assert_array_equal([float(x[col["time"]]) for x in rows], r.times)
    np.testing.assert_array_equal([float(x[col["sigma_ensemble"]]) for x in rows],
                                  np.sqrt(r.ensemble_variance[:, 0]))
    np.testing.assert_array_equal([float(x[col["sigma_propagated"]]) for x in rows],
                                  np.sqrt(r.propagated_variance[:, 0]))
