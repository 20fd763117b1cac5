"""covprop.sweep on a 2-worker LocalCluster (loopback) gives exactly the serial results."""

import numpy as np
import pytest

import covprop
import covprop.sweep as sw

distributed = pytest.importorskip("distributed")

TEMPLATE = """
name: gm_sweep
blocks:
  - name: b
    type: gauss_markov
    sigma: ${sigma}
    tau_s: ${tau}
measurements:
  - name: z
    states: {b.x: 1.0}
    sigma: 0.5
    period: ${period}
    outages: [[20.5, 40.5]]
"""


def after_outage(result, params):
    k = [i for i, (t, kind) in enumerate(zip(result.times, result.record_kinds))
         if kind == "predicted" and t >= 40.5][0]
    return {"sigma_after_outage": float(result.sigma[k, 0]), "t": float(result.times[k])}


def test_grid_points_and_template():
    pts = sw.grid_points({"a": [1, 2], "b": ["x", "y", "z"]})
    assert pts[:2] == [{"a": 1, "b": "x"}, {"a": 1, "b": "y"}] and len(pts) == 6
    m = sw.model_from_template(TEMPLATE, {"sigma": 2.0, "tau": 10.0, "period": 1.0})
    assert covprop.steady_state(m).P[0, 0] == pytest.approx(4.0, rel=1e-14)
    with pytest.raises(ValueError, match=r"placeholder \$\{period\}"):
        sw.model_from_template(TEMPLATE, {"sigma": 2.0, "tau": 10.0})


def test_dask_sweep_and_monte_carlo_equal_serial():
    grid = {"sigma": [1.0, 2.0], "tau": [5.0, 50.0], "period": [1.0, 2.0]}
    kw = {"duration": 50.0, "dt": 0.5, "record_interval": 0.5}
    serial = sw.sweep(TEMPLATE, grid, analyze_kwargs=kw, measure=after_outage, client="serial")
    from dask.distributed import Client, LocalCluster

    # Two workers in this process (the analyses release the GIL, so they do run in parallel),
    # talking TCP over loopback: every task and result is pickled as on a real cluster, without
    # the seconds each spawned worker process would spend importing dask.
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                      host="127.0.0.1", dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask_rows = sw.sweep(TEMPLATE, grid, analyze_kwargs=kw, measure=after_outage,
                             client=client)
        # the same code pointed at a scheduler address (a real cluster's tcp://host:8786)
        by_address = sw.sweep(TEMPLATE, grid, analyze_kwargs=kw,
                              measure=after_outage, scheduler=cluster.scheduler_address)
        gm = sw.model_from_template(TEMPLATE, {"sigma": 1.0, "tau": 5.0, "period": 1.0})
        mc = sw.monte_carlo(gm, 30, 3, client=client, duration=5.0, dt=0.5, seed=4)
    drop = lambda rows: [{k: v for k, v in r.items() if k != "seconds"}
                         for r in sw.as_records(rows)]
    assert drop(dask_rows) == drop(serial)  # bitwise: same floats
    assert drop(by_address) == drop(serial)
    assert len(drop(serial)) == 8 and all(r["status"] == "success" for r in drop(serial))
    # σ after the outage grows with σ of the process and with the measurement period
    s = {(r["sigma"], r["tau"], r["period"]): r["sigma_after_outage"] for r in drop(serial)}
    assert s[(2.0, 5.0, 1.0)] > s[(1.0, 5.0, 1.0)]
    one = covprop.simulate(gm, runs=30, duration=5.0, dt=0.5, seed=4)
    np.testing.assert_array_equal(mc.ensemble_variance, one.ensemble_variance)
    np.testing.assert_array_equal(mc.nees, one.nees)
    arr = sw.as_structured(serial)
    assert arr.shape == (8,) and arr["sigma_after_outage"].dtype == np.float64
