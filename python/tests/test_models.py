"""Model files, steady states and Monte Carlo shards from Python."""

import pickle

import numpy as np
import pytest

import covprop


def test_load_model_fields(root):
    m = covprop.load_model(root / "examples" / "models" / "ins69_gnss.yaml")
    n = m.num_states
    assert n == 69 and len(m.state_names) == n and m.state_names[0] == "nav.r.N"
    assert m.F.shape == (n, n) and m.G.shape[0] == n and m.Qc.shape == (m.G.shape[1],) * 2
    assert m.P0.shape == (n, n)
    np.testing.assert_array_equal(m.P0, m.P0.T)
    np.testing.assert_array_equal(m.Qc, m.Qc.T)
    assert len(m.noise_names) == m.G.shape[1]
    assert m.measurements and m.measurements[0]["H"].shape[1] == n
    assert not m.discrete and "ins69" in repr(m)
    # The YAML travels with the model: a pickled copy is the same model.
    m2 = pickle.loads(pickle.dumps(m))
    np.testing.assert_array_equal(m2.F, m.F)
    assert m2.state_names == m.state_names and m2.source == m.source


def test_bad_model_file(tmp_path):
    with pytest.raises(ValueError, match="no-such-file"):
        covprop.load_model(tmp_path / "no-such-file.yaml")
    bad = "name: x\nblocks:\n  - name: b\n    type: no_such_type\n"
    with pytest.raises(ValueError, match=r"^<bad>:\d+: "):
        covprop.load_model_string(bad, "<bad>")


GM = """
name: gm
dt: 0.5
duration: 20
blocks:
  - name: b
    type: gauss_markov
    sigma: 2.0
    tau_s: 10.0
"""


def test_analysis_bad_input_is_value_error(root):
    m = covprop.load_model_string(GM)
    with pytest.raises(ValueError, match="duration"):
        covprop.analyze(m, duration=-1.0)
    with pytest.raises(ValueError, match="nope"):
        covprop.analyze(m, consider_states=["nope"])
    with pytest.raises(ValueError, match="dt"):
        covprop.simulate(m, runs=2, duration=1.0, dt=float("nan"))


def test_steady_state_closed_form():
    m = covprop.load_model_string(GM)
    s = covprop.steady_state(m)
    assert s.complete and s.P[0, 0] == pytest.approx(4.0, rel=1e-14)  # σ² of the process


def test_analyze_unaided_gauss_markov_closed_form():
    # P(t) = σ² for a process started in its steady state.
    r = covprop.analyze(covprop.load_model_string(GM))
    np.testing.assert_allclose(r.sigma[:, 0], 2.0, rtol=1e-13)
    assert r.times[-1] == 20.0 and r.summary.dt == 0.5
    assert r.budget.shape[1:] == (1, len(r.budget_sources))
    np.testing.assert_allclose(r.budget[-1].sum(axis=1), 4.0, rtol=1e-12)


def test_filter_steady_state_scalar_closed_form():
    # x' = -x/τ + w with a direct measurement: the discrete filter of the scalar Riccati.
    m = covprop.load_model_string(GM)
    z = [{"name": "z", "states": {m.state_names[0]: 1.0}, "sigma": 1.0}]
    s = covprop.filter_steady_state(m, z, dt=0.5)
    d = s.discrete
    a = np.exp(-0.5 / 10.0)
    q = 4.0 * (1 - a * a)
    P = d.P_prior[0, 0]  # P = a² P R / (P + R) + q
    assert P == pytest.approx(a * a * P / (P + 1.0) + q, rel=1e-13)
    assert d.P_posterior[0, 0] == pytest.approx(P / (P + 1.0), rel=1e-13)
    with pytest.raises(ValueError, match="no state named"):
        covprop.filter_steady_state(m, [{"name": "z", "states": {"nope": 1.0}, "sigma": 1.0}],
                                    dt=0.5)


def test_monte_carlo_shards_merge_exactly():
    m = covprop.load_model_string(GM)
    whole = covprop.simulate(m, runs=60, seed=3)
    a = covprop.simulate(m, runs=25, seed=3, first_run=0)
    b = covprop.simulate(m, runs=35, seed=3, first_run=25)
    merged = covprop.merge_monte_carlo(m, [pickle.loads(pickle.dumps(b.sums)), a], seed=3)
    np.testing.assert_array_equal(merged.ensemble_variance, whole.ensemble_variance)
    np.testing.assert_array_equal(merged.nees, whole.nees)
    assert merged.summary.runs == 60
    np.testing.assert_allclose(whole.propagated_variance[:, 0], 4.0, rtol=1e-13)
