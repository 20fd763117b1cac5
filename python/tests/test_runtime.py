"""Copies of the inputs, the GIL, Ctrl-C and cancellation tokens (docs/python.md)."""

import _thread
import threading
import time

import numpy as np
import pytest

import covprop
from covprop import _covprop
from conftest import spd_matrix, stable_matrix


def test_inputs_are_read_from_the_callers_buffer():
    rng = np.random.default_rng(0)
    A, Q = stable_matrix(rng, 40), spd_matrix(rng, 40)
    for layout in (np.asfortranarray(Q), np.ascontiguousarray(Q), Q[::1, ::1]):
        covprop.solve_lyapunov(A, layout)
        address, copies = _covprop._last_input()
        # float64 in any memory order: read in place, one copy into the library's Matrix
        assert address == layout.ctypes.data and copies == 1
    covprop.solve_lyapunov(A, Q.astype(np.float32))
    assert _covprop._last_input()[1] == 2  # dtype converted first
    reversed_rows = Q[::-1]
    covprop.solve_lyapunov(A, reversed_rows)
    assert _covprop._last_input()[1] == 2  # a negative stride is made plain first
    # Results come back as Fortran-ordered arrays owning the library's matrix (no copy).
    P, _ = covprop.solve_lyapunov(A, Q)
    assert P.flags.f_contiguous and P.flags.owndata is False


def test_gil_is_released_during_a_solve():
    rng = np.random.default_rng(1)
    A, Q = stable_matrix(rng, 200), spd_matrix(rng, 200)
    started = threading.Event()
    window = []

    def solve():
        started.set()
        t0 = time.perf_counter()
        covprop.solve_lyapunov(A, Q, num_threads=1)
        window.extend([t0, time.perf_counter()])

    t = threading.Thread(target=solve)
    t.start()
    started.wait()
    ticks = []
    while t.is_alive():  # each tick needs the GIL; sleeping leaves the CPU to the solve
        ticks.append(time.perf_counter())
        time.sleep(0.0005)
    t.join()
    t0, t1 = window
    margin = 0.1 * (t1 - t0)
    # Had the solve held the GIL, no tick could fall inside it (only around its entry and exit).
    inside = [x for x in ticks if t0 + margin < x < t1 - margin]
    assert len(inside) >= 5, (len(ticks), t1 - t0)


def test_ctrl_c_stops_a_long_analysis(root):
    m = covprop.load_model(root / "examples" / "models" / "ins69.yaml")
    timer = threading.Timer(0.3, _thread.interrupt_main)  # what Ctrl-C does
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        covprop.analyze(m, duration=360000.0, dt=0.01)  # 36 million steps: many minutes
    elapsed = time.perf_counter() - t0
    timer.join()
    assert elapsed < 60.0  # seconds once stopped, even on a loaded machine
    # Only that run stopped: the next one completes.
    r = covprop.analyze(m, duration=1.0, dt=0.01)
    assert r.summary.status == "success" and r.summary.steps_done == 100


def test_ctrl_c_stops_a_monte_carlo_run(root):
    m = covprop.load_model(root / "examples" / "models" / "ins69.yaml")
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        covprop.simulate(m, runs=10 ** 6, duration=10.0, dt=0.01, record_every=100,
                         num_threads=1)
    timer.join()
    assert time.perf_counter() - t0 < 60.0  # the whole ensemble: hours


def test_token_cancels_from_another_thread(root):
    m = covprop.load_model(root / "examples" / "models" / "ins69.yaml")
    token = covprop.CancellationToken()
    threading.Timer(0.2, token.cancel).start()
    r = covprop.analyze(m, duration=36000.0, dt=0.01, cancel=token, check=False)
    s = r.summary
    assert token.cancelled and s.status == "cancelled" and 0 < s.steps_done < s.steps
    assert len(r.times) >= 1 and r.sigma.shape == (len(r.times), m.num_states)
    token2 = covprop.CancellationToken()
    token2.cancel()
    with pytest.raises(covprop.CovpropError) as info:
        covprop.propagate(np.eye(2), np.eye(2), np.eye(2), 10 ** 7, cancel=token2)
    assert info.value.summary.status == "cancelled"
