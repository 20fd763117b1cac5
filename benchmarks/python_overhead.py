#!/usr/bin/env python3
"""What calling covprop from Python costs over the C++ call (issue 19's goal: at most 20 µs
more for a 9-state Lyapunov solve), measured in the same run:

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python_overhead.py [--repeats N]

C++: covprop._covprop._time_lyapunov times SolveLyapunov in a C++ loop (inputs converted once).
Python: covprop.solve_lyapunov(A, Q) per call (argument conversion, options, GIL release,
result arrays and summary object included). Medians of N calls each, interleaved in rounds
so that machine load hits both alike; also the 1000-state solve, where the one input copy
into the library's matrices is visible. Not part of CI (docs/python.md#overhead).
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    measure(9, args.repeats, args.rounds)
    measure(1000, 1, 3)


if __name__ == "__main__":
    main()
