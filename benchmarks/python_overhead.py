#!/usr/bin/env python3
"""What calling covprop from Python costs over the C++ call (issue 19's goal: at most 20 µs
more for a 9-state Lyapunov solve), measured in the same run:

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python_overhead.py [--repeats N]

C++: covprop._covprop._time_lyapunov times SolveLyapunov in a C++ loop (inputs converted once).
Python: covprop.solve_lyapunov(A, Q) per call (argument conversion, options, GIL release,
result arrays and summary object included). Medians of N calls each, interleaved in rounds
so that machine load hits both alike; also the 1000-state solve (Fortran-ordered inputs,
read in place: docs/python.md#copies) and, on an O(n^2) solve where it is visible, the cost
of the one 8 MB copy a C-ordered nonsymmetric input takes. Not part of CI
(docs/python.md#overhead).
"""

import argparse
import statistics
import time

import numpy as np

import covprop
from covprop import _covprop


def problem(n, seed=9):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    B = rng.standard_normal((n, n))
    return np.asfortranarray(A), np.asfortranarray(B @ B.T / n + np.eye(n))


def python_times(A, Q, repeats):
    """Wall seconds of `repeats` covprop.solve_lyapunov calls."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        covprop.solve_lyapunov(A, Q)
        out.append(time.perf_counter() - t0)
    return out


def measure(n, repeats, rounds):
    A, Q = problem(n)
    options = _covprop.LyapunovOptions()
    cpp, py = [], []
    python_times(A, Q, min(repeats, 20))  # warm-up (TBB, caches)
    for _ in range(rounds):
        cpp += _covprop._time_lyapunov("continuous", A, Q, options, repeats)
        py += python_times(A, Q, repeats)
    c, p = statistics.median(cpp), statistics.median(py)
    print(f"n = {n:4d}: C++ {c * 1e6:10.1f} µs   Python {p * 1e6:10.1f} µs   "
          f"overhead {(p - c) * 1e6:8.1f} µs  ({len(py)} calls each)")
    return c, p


def measure_copy(n, repeats, rounds):
    """The input copy on its own: a diagonal A (an O(n^2) solve, no residual) with the same
    nonsymmetric Q in Fortran order (mapped) and in C order (copied once by the binding)."""
    rng = np.random.default_rng(3)
    A = np.asfortranarray(-np.diag(1.0 + rng.random(n)))
    Qf = np.asfortranarray(rng.standard_normal((n, n)))
    Qc = np.ascontiguousarray(Qf)
    f, c, plain = [], [], []
    kw = dict(method="bartels-stewart", compute_residual=False, num_threads=1)
    for _ in range(rounds):
        for _ in range(repeats):
            t0 = time.perf_counter()
            np.array(Qf, order="F", copy=True)  # what the binding did for each F input before
            plain.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            covprop.solve_lyapunov(A, Qf, **kw)
            f.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            covprop.solve_lyapunov(A, Qc, **kw)
            c.append(time.perf_counter() - t0)
    mf, mc = statistics.median(f), statistics.median(c)
    print(f"n = {n:4d}, O(n^2) solve: Q in Fortran order {mf * 1e3:7.2f} ms   in C order "
          f"{mc * 1e3:7.2f} ms   one copy {(mc - mf) * 1e3:6.2f} ms  ({len(f)} calls each)")
    print(f"          a contiguous copy of Q (NumPy, fresh buffer) "
          f"{statistics.median(plain) * 1e3:7.2f} ms")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    measure(9, args.repeats, args.rounds)
    measure(1000, 1, args.rounds)
    measure_copy(1000, 20, args.rounds)


if __name__ == "__main__":
    main()
