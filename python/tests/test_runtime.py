"""Copies of the inputs, the GIL, Ctrl-C and cancellation tokens (docs/python.md)."""

import _thread
import functools
import threading
import time

import numpy as np
import pytest

import covprop
from covprop import _covprop
from conftest import spd_matrix, stable_matrix


def _trace(names):
    """(address, copies) of the last dense inputs called `names`, from the binding's trace."""
    trace = {name: (address, copies) for name, address, copies in _covprop._last_inputs()}
    return [trace[name] for name in names]


def test_a_1000_by_1000_fortran_solve_copies_no_input():
    # The goal of issue 19: F-ordered float64 A and Q reach the library as maps of the NumPy
    # buffers (the solver then copies A into its own Schur workspace: the algorithm's copy).
    rng = np.random.default_rng(7)
    n = 1000
    A = np.asfortranarray(-np.diag(1.0 + rng.random(n)))  # diagonal: a fast O(n^2) solve
    G = rng.standard_normal((n, 8))
    Q = np.asfortranarray(G @ G.T + np.eye(n))
    P, s = covprop.solve_lyapunov(A, Q, compute_residual=False)
    (a_address, a_copies), (q_address, q_copies) = _trace(["A", "Q"])
    assert (a_address, a_copies) == (A.ctypes.data, 0)
    assert (q_address, q_copies) == (Q.ctypes.data, 0)
    d = -np.diag(A)
    np.testing.assert_allclose(P, Q / (d[:, None] + d[None, :]), rtol=1e-15, atol=0)
    # C order: A (not symmetric) is copied once; Q (exactly symmetric) is read in place, as its
    # transpose is itself; float32 is converted once. (An A with eigenvalues 1 and -1 makes
    # these calls stop after the uniqueness test: the conversions are what is tested here.)
    Ac = np.ascontiguousarray(A + np.triu(np.full((n, n), 1e-3), 1))
    Ac[0, 0] = -Ac[1, 1]
    _, s = covprop.solve_lyapunov(Ac, np.ascontiguousarray(Q), check=False)
    assert s.status == "no-unique-solution"
    assert [c for _, c in _trace(["A", "Q"])] == [1, 0]
    covprop.solve_lyapunov(A, Q.astype(np.float32), compute_residual=False)
    assert [c for _, c in _trace(["A", "Q"])] == [0, 1]


def test_inputs_are_read_from_the_callers_buffer():
    rng = np.random.default_rng(0)
    A, Q = stable_matrix(rng, 40), spd_matrix(rng, 40)
    Q = (Q + Q.T) / 2  # exactly symmetric
    N = rng.standard_normal((40, 40))  # not symmetric
    reference = {}
    for label, layout, copies in (
        ("F", np.asfortranarray(Q), 0),
        ("C symmetric", np.ascontiguousarray(Q), 0),  # its transpose is itself
        ("F slice", np.asfortranarray(np.pad(Q, ((0, 3), (0, 0))))[:40], 0),  # outer stride 43
        ("C nonsymmetric", np.ascontiguousarray(N), 1),
        ("float32", np.asfortranarray(N).astype(np.float32), 1),  # converted once
        ("reversed", N[::-1], 1),  # a negative stride is made plain once
    ):
        P, _ = covprop.solve_lyapunov(A, layout, check=False)
        address, n_copies = _covprop._last_input()
        assert n_copies == copies, label
        if copies == 0:
            assert address == layout.ctypes.data, label
        # every layout gives bitwise the result of the same values in a Fortran-ordered array
        expected, _ = covprop.solve_lyapunov(
            A, np.asfortranarray(layout, dtype=np.float64), check=False)
        assert np.array_equal(P, expected), label
    # Calls that take a Matrix in C++ (here the residual) copy once, from the buffer itself.
    covprop.relative_residual("continuous", A, Q, P)
    assert _covprop._last_input()[1] == 1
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


@functools.lru_cache(maxsize=1)
def _endless_low_rank(n=1000):
    """A low-rank problem ADI cannot finish: a dense symmetric A with eigenvalues in
    [-1.5, -1] and one given shift -1e-6 contract the residual by about 1 - 2e-6 per step; a
    step is a pair of dense triangular solves (about 0.1 ms) and adds one column (8 kB) to Z,
    so the cap of 6 x 10^4 steps bounds the memory of a run that failed to stop (480 MB)."""
    import scipy.sparse as sp

    rng = np.random.default_rng(5)
    G = rng.standard_normal((n, n // 10))
    S = G @ G.T
    A = -(np.eye(n) + 0.5 * S / np.linalg.norm(S))  # ||S||_2 <= ||S||_F
    options = dict(shifts=[-1e-6], max_iterations=6 * 10 ** 4, compress=False,
                   exact_residual=False)
    return sp.csc_matrix(A), np.ones((n, 1)), options


def test_ctrl_c_stops_a_low_rank_solve():
    A, B, options = _endless_low_rank()
    t0 = time.perf_counter()
    covprop.solve_lyapunov_low_rank(A, B, check=False, **dict(options, max_iterations=2000))
    per_step = (time.perf_counter() - t0) / 2000  # (an upper bound: the set-up included)
    token = covprop.CancellationToken()  # to see that Ctrl-C cancelled the library's run
    timer = threading.Timer(0.3, _thread.interrupt_main)
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        covprop.solve_lyapunov_low_rank(A, B, cancel=token, **options)
    elapsed = time.perf_counter() - t0
    timer.join()
    assert token.cancelled
    # Stopped within a step of the interrupt, not after all steps (about 6 s here).
    assert elapsed < 0.3 + 0.5 * options["max_iterations"] * per_step


def test_token_cancels_a_low_rank_solve_from_another_thread():
    A, B, options = _endless_low_rank()
    token = covprop.CancellationToken()
    threading.Timer(1.0, token.cancel).start()  # after the factorization, while iterating
    Z, s = covprop.solve_lyapunov_low_rank(A, B, cancel=token, check=False, **options)
    assert token.cancelled and s.status == "cancelled", s.brief_report()
    assert 0 < s.iterations < options["max_iterations"] and Z.size == 0
    assert len(s.residual_history) == s.iterations
    with pytest.raises(covprop.CovpropError) as info:  # check=True: the summary travels
        covprop.solve_lyapunov_low_rank(A, B, cancel=token, **options)
    assert info.value.summary.status == "cancelled" and info.value.summary.iterations == 0
