#!/usr/bin/python3
"""SciPy side of the Riccati and low-rank comparisons (docs/riccati.md, docs/benchmarks.md).

    scipy_riccati.py collections DIR [--out FILE]
    scipy_riccati.py dense DIR BENCH_JSON [--out FILE]
    scipy_riccati.py rail RAIL_DIR COVPROP [--sizes N,...] [--radi] [--bench BENCH]
                     [--baseline-bench BENCH] [--repetitions R] [--out FILE]

dense: the problems that covprop-bench's riccati cases wrote to DIR (COVPROP_BENCH_RICCATI_DIR)
timed with solve_continuous_are / solve_discrete_are (process CPU time, like covprop-bench),
next to the covprop and SB02OD medians of BENCH_JSON (the same run); the dual mapping as in
riccati_bench.cpp (A -> A^T, B = C^T).

rail: a plain SciPy LR-ADI (SuperLU, 16 log-spaced real shifts between the extreme eigenvalues
of the pencil, one factorization per shift reused while the shifts cycle, stop at
||W^T W||_F / ||B^T B||_F <= 1e-10) on the steel-rail models against `COVPROP lyap continuous
... --b` (and with --radi `COVPROP riccati continuous ... --b`, R = I) in the same run. Times
are CPU seconds (user + system: the tool's from the kernel, SciPy's process_time), so that a
loaded machine does not distort the ratio; run with OPENBLAS_NUM_THREADS=1. The tool's time
includes reading the files and writing Z as text (the SciPy time excludes reading); with
--bench, covprop-bench's BM_LowRankRailExact gives the library's own CPU time (with the exact
residual, like the tool), and the SciPy ratio is taken against it; it also runs with two BLAS
threads (wall time, the only time that counts the BLAS helper threads). With --repetitions R
every timed case runs R times, interleaved (library, library with 2 threads, the
--baseline-bench build, SciPy; then again), and the minimum of each is reported.

DIR is what covprop-riccati-collections wrote (cases.tsv and one folder of Matrix Market files
per case). For every case SciPy's solve_continuous_are / solve_discrete_are solves the regulator
equation of the collection; then the same measure is computed for covprop, SB02OD and SciPy:
the forward error ||X - X_exact||_F / ||X_exact||_F where the collection gives the exact
solution, else the relative residual of docs/conventions.md (terms as there, the residual and
its terms formed in extended precision, numpy.longdouble). The markdown table goes to FILE
(default: standard output).
"""
import argparse
import csv
import math
import os
import resource
import sys

import numpy as np
import scipy
import scipy.io
import scipy.linalg

EPS = np.finfo(float).eps
LD = np.longdouble


def read(path):
    if not os.path.exists(path):
        return None
    m = scipy.io.mmread(path)
    return np.asarray(m.todense() if hasattr(m, "todense") else m, dtype=float)


def solve_ld(M, W):
    """M^{-1} W with one refinement step whose residual is formed in long double."""
    M64, W64 = np.asarray(M, float), np.asarray(W, float)
    Y = np.linalg.solve(M64, W64)
    r = np.asarray(W, LD) - np.asarray(M, LD) @ np.asarray(Y, LD)
    return np.asarray(Y, LD) + np.asarray(np.linalg.solve(M64, np.asarray(r, float)), LD)


def fro(M):
    return float(np.sqrt(np.sum(np.asarray(M, LD) ** 2)))


def residual(continuous, A, B, Q, R, S, X):
    """Relative residual of the regulator equation (the dual of covprop's filter equation)."""
    A, B, Q, R, X = (np.asarray(M, LD) for M in (A, B, Q, R, X))
    if continuous:
        AX = A.T @ X
        W = X @ B
        gain = W @ solve_ld(R, W.T)
        res = AX + AX.T - gain + Q
        den = 2 * fro(AX) + fro(gain) + fro(Q)
    else:
        AXA = A.T @ X @ A
        W = A.T @ X @ B + (np.asarray(S, LD) if S is not None else 0)
        M = R + B.T @ X @ B
        gain = W @ solve_ld(M, W.T)
        res = AXA - X - gain + Q
        den = fro(AXA) + fro(gain) + fro(Q) + fro(X)
    return fro(res) / den if den > 0 else fro(res)


def closed_loop_margin(continuous, A, B, R, S, X):
    """max Re (continuous) or max |.| - 1 (discrete) of the regulator closed loop; < 0: stable."""
    try:
        if continuous:
            K = np.linalg.solve(R, B.T @ X)
            ev = np.linalg.eigvals(A - B @ K)
            return float(np.max(ev.real))
        W = B.T @ X @ A + (S.T if S is not None else 0)
        K = np.linalg.solve(R + B.T @ X @ B, W)
        ev = np.linalg.eigvals(A - B @ K)
        return float(np.max(np.abs(ev))) - 1.0
    except (np.linalg.LinAlgError, ValueError):
        return float("nan")


def fmt(v):
    return "–" if v is None or not math.isfinite(v) else f"{v:.1e}"


def collections(args):
    root = args.dir
    with open(os.path.join(root, "cases.tsv")) as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    lines = ["| example | parameter | n | measure | covprop | SB02OD | SciPy | rcond est. "
             "(covprop) | verdict |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    tally = {}
    for row in rows:
        ex, par = row["example"], row["parameter"]
        if row["generator"] != "ok":
            lines.append(f"| {ex} | {par} | – | – | – | – | – | – | not generated: "
                         f"{row['generator']} |")
            tally["not generated"] = tally.get("not generated", 0) + 1
            continue
        d = os.path.join(root, row["id"])
        cont = row["kind"] == "continuous"
        A, B, Q, R = (read(os.path.join(d, k + ".mtx")) for k in "ABQR")
        S, Xe = read(os.path.join(d, "S.mtx")), read(os.path.join(d, "X.mtx"))
        sols = {"covprop": read(os.path.join(d, "X_covprop.mtx")),
                "SB02OD": read(os.path.join(d, "X_sb02od.mtx"))}
        fails = {}
        if row["covprop_status"] != "success":
            fails["covprop"] = (row["covprop_status"] + ": " + row["covprop_message"]).strip()
        if row["sb02od_info"] not in ("0", ""):
            fails["SB02OD"] = "info " + row["sb02od_info"]
        try:
            with np.errstate(all="ignore"):
                if cont:
                    sols["SciPy"] = scipy.linalg.solve_continuous_are(A, B, Q, R)
                else:
                    sols["SciPy"] = scipy.linalg.solve_discrete_are(A, B, Q, R, s=S)
        except (np.linalg.LinAlgError, ValueError) as err:
            fails["SciPy"] = type(err).__name__ + ": " + str(err).split("\n")[0]
            sols["SciPy"] = None
        measure = "fwd" if Xe is not None else "res"
        value, note = {}, {}
        for name, X in sols.items():
            if X is None or not np.all(np.isfinite(X)):
                continue
            with np.errstate(all="ignore"):
                if Xe is not None:
                    value[name] = fro(np.asarray(X, LD) - np.asarray(Xe, LD)) / fro(Xe)
                else:
                    value[name] = residual(cont, A, B, Q, R, S, X)
                if closed_loop_margin(cont, A, B, R, S, X) >= 0 and name not in fails:
                    note[name] = " (not stabilizing)"
        refs = [value[k] for k in ("SB02OD", "SciPy")
                if k in value and k not in fails and k not in note and math.isfinite(value[k])]
        best = min(refs) if refs else None

        def cell(name):
            if name in fails:
                shown = fmt(value.get(name)) + " " if name in value else ""
                return f"{shown}fail ({fails[name][:60]})"
            return fmt(value.get(name)) + note.get(name, "")

        if "covprop" in fails:
            verdict = "refused"
        elif best is None:
            verdict = "no reference" if value.get("covprop", 1) <= 1e-12 else "no reference, check"
        elif value.get("covprop", math.inf) <= 10 * max(best, EPS):
            verdict = "ok"
        else:
            verdict = f"WORSE ({value['covprop'] / max(best, EPS):.0f}× best)"
        tally[verdict.split(" (")[0]] = tally.get(verdict.split(" (")[0], 0) + 1
        lines.append(f"| {ex} | {par} | {row['n']} | {measure} | {cell('covprop')} | "
                     f"{cell('SB02OD')} | {cell('SciPy')} | {row['rcond_estimate'] or '–'} | "
                     f"{verdict} |")
    lines.append("")
    lines.append("Tally: " + ", ".join(f"{k} {v}" for k, v in sorted(tally.items()))
                 + f" (SciPy {scipy.__version__}, NumPy {np.__version__}).")
    text = "\n".join(lines) + "\n"
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0


def dense(args):
    import glob
    import json
    import time
    with open(args.bench_json) as f:
        run = json.load(f)
    med = {}
    for b in run["benchmarks"]:
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b.get("time_unit", "ns")]
        # "riccati/<kind>/<case>/n:<n>/process_time/real_time" -> "riccati/<kind>/<case>/<n>"
        parts = [x for x in b.get("run_name", b["name"]).split("/")
                 if x not in ("process_time", "real_time") and ":" not in x or x.startswith("n:")]
        med["/".join(x[2:] if x.startswith("n:") else x for x in parts)] = (b["cpu_time"] * scale, b)
    lines = ["| kind | n | p | SB02OD s | SciPy s | covprop auto s | auto / SB02OD | auto / SciPy "
             "| residual SB02OD | residual SciPy | residual auto |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for path in sorted(glob.glob(os.path.join(args.dir, "riccati_*_A.mtx")),
                       key=lambda p: (p.split("_")[-3], int(p.split("_")[-2]))):
        stem = path[:-len("A.mtx")]
        kind, n = stem.split("_")[-3], int(stem.split("_")[-2])
        F, C, Q, R = (read(stem + k + ".mtx") for k in "ACQR")
        a, b = F.T.copy(), C.T.copy()
        cont = kind == "continuous"
        solve = scipy.linalg.solve_continuous_are if cont else scipy.linalg.solve_discrete_are
        t0 = time.process_time()
        X = solve(a, b, Q, R)
        t = time.process_time() - t0
        res = residual(cont, a, b, Q, R, None, X)
        sb = med.get(f"riccati/{kind}/sb02od/{n}")
        au = med.get(f"riccati/{kind}/auto/{n}")

        def ratio(x, y):
            return f"{x[0] / y:.3f}" if x and y else "–"

        lines.append(f"| {kind} | {n} | {C.shape[0]} | {sb[0]:.3g} | {t:.3g} | "
                     f"{au[0]:.3g} | {ratio(au, sb[0]) if sb else '–'} | {ratio(au, t)} | "
                     f"{fmt(sb[1].get('relative_residual')) if sb else '–'} | {fmt(res)} | "
                     f"{fmt(au[1].get('relative_residual')) if au else '–'} |"
                     if sb and au else
                     f"| {kind} | {n} | {C.shape[0]} | – | {t:.3g} | – | – | – | – | {fmt(res)} | – |")
    emit("\n".join(lines) + "\n", args.out)
    return 0


def lr_adi(A, E, B, tol=1e-10, nshifts=16, maxit=500):
    """Plain G-LR-ADI for A X E^T + E X A^T + B B^T = 0 (A, E symmetric, the pencil stable)."""
    import scipy.sparse.linalg as sla
    lmax = abs(sla.eigsh(A, k=1, M=E, which="LM", tol=1e-2, return_eigenvectors=False)[0])
    lmin = abs(sla.eigsh(A, k=1, M=E, sigma=0, which="LM", tol=1e-2,
                         return_eigenvectors=False)[0])
    shifts = -np.logspace(np.log10(lmin), np.log10(lmax), nshifts)
    W = np.array(B, dtype=float)
    bnorm = np.linalg.norm(W.T @ W)
    factors, cols = {}, []
    res = math.inf
    it = 0
    while it < maxit:
        k = it % nshifts
        if k not in factors:
            factors[k] = sla.splu((A + shifts[k] * E).tocsc())
        V = factors[k].solve(W)
        cols.append(math.sqrt(-2.0 * shifts[k]) * V)
        W = W - 2.0 * shifts[k] * (E @ V)
        it += 1
        res = np.linalg.norm(W.T @ W) / bnorm
        if res <= tol:
            break
    return np.hstack(cols), it, res


def bench_seconds(bench, n, threads):
    """BM_LowRankRailExact/n of covprop-bench (the library solve with its exact residual, as
    the tool does): (CPU seconds of the main thread, wall seconds), with `threads` BLAS
    threads. With one thread the main thread does all of LR-ADI's work, so its CPU time is the
    solve's; with more, only the wall time counts the BLAS helpers."""
    import json
    import subprocess
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads))
    out = subprocess.run([bench, f"--benchmark_filter=^BM_LowRankRailExact/{n}/",
                          "--benchmark_format=json"], capture_output=True, text=True, env=env)
    for b in json.loads(out.stdout).get("benchmarks", []):
        if not b.get("error_occurred"):
            unit = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b.get("time_unit", "s")]
            return b["cpu_time"] * unit, b["real_time"] * unit
    return None, None


def rail(args):
    """Per size, R repetitions interleaved: covprop-bench with 1 BLAS thread (CPU), the same
    with 2 (wall), the --baseline-bench build with 1 (CPU), SciPy's LR-ADI (CPU); min of each."""
    import json
    import subprocess
    import tempfile
    import time
    reps = max(1, args.repetitions)
    base = args.baseline_bench
    head = ["n", "covprop library s (1 thread, CPU)", "SciPy LR-ADI s (CPU)",
            "SciPy / covprop"]
    if base:
        head += ["baseline library s (1 thread, CPU)", "baseline / covprop"]
    head += ["covprop library s (2 threads, wall)", "SciPy / covprop (2 threads)",
             "covprop lyap --b s (tool, with I/O)", "covprop iterations, rank",
             "SciPy iterations, rank, ‖WᵀW‖/‖BᵀB‖"]
    if args.radi:
        head += ["covprop riccati --b s (tool)", "RADI / lyap (tools)",
                 "RADI relative residual, iterations, rank"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    tmp = tempfile.mkdtemp()
    eye = os.path.join(tmp, "I6.mtx")
    scipy.io.mmwrite(eye, np.eye(6))

    def tool(*cmd):
        """The command's JSON and its CPU time (user + system, from the kernel)."""
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        out = subprocess.run([args.covprop, *cmd, "--json"], capture_output=True, text=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return json.loads(out.stdout), cpu

    def best(xs):
        xs = [x for x in xs if x is not None]
        return min(xs) if xs else None

    def g(x):
        return "–" if x is None else f"{x:.3g}"

    def ratio(a, b):
        return "–" if a is None or b is None else f"{a / b:.2f}"

    for n in [int(x) for x in args.sizes.split(",")]:
        f = {k: os.path.join(args.rail_dir, f"rail_{n}_{k}.mtx") for k in "ABCE"}
        if not all(os.path.exists(p) for p in f.values()):
            lines.append(f"| {n} | no data |" + " |" * (len(head) - 2))
            continue
        A = scipy.io.mmread(f["A"]).tocsc()
        E = scipy.io.mmread(f["E"]).tocsc()
        B = read(f["B"])
        lib1, lib2, old1, sp = [], [], [], []
        for _ in range(reps):
            if args.bench:
                lib1.append(bench_seconds(args.bench, n, 1)[0])
                lib2.append(bench_seconds(args.bench, n, 2)[1])
            if base:
                old1.append(bench_seconds(base, n, 1)[0])
            t0 = time.process_time()
            Z, it, res = lr_adi(A, E, B)
            sp.append(time.process_time() - t0)
        ly, t_ly = tool("lyap", "continuous", f["A"], "--b", f["B"], "--e", f["E"], "--factor",
                        os.path.join(tmp, "Zl.mtx"))
        l1, l2, o1, s1 = best(lib1), best(lib2), best(old1), best(sp)
        cells = [str(n), g(l1), g(s1), ratio(s1, l1)]
        if base:
            cells += [g(o1), ratio(o1, l1)]
        cells += [g(l2), ratio(s1, l2), g(t_ly), f"{ly['iterations']}, {ly['rank']}",
                  f"{it}, {Z.shape[1]}, {res:.1e}"]
        if args.radi:
            ra, t_ra = tool("riccati", "continuous", f["A"], f["C"], eye, "--b", f["B"], "--e",
                            f["E"], "--factor", os.path.join(tmp, "Zr.mtx"))
            cells += [g(t_ra), ratio(t_ra, t_ly),
                      f"{fmt(ra['relative_residual'])}, {ra['iterations']}, {ra['rank']}"]
        row = "| " + " | ".join(cells) + " |"
        lines.append(row)
        print(row, file=sys.stderr, flush=True)
    emit("\n".join(lines) + "\n", args.out)
    return 0


def emit(text, out):
    if out:
        with open(out, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("collections", help="CAREX/DAREX table from covprop-riccati-collections")
    c.add_argument("dir")
    c.add_argument("--out")
    c.set_defaults(run=collections)
    d = sub.add_parser("dense", help="SciPy on covprop-bench's dense Riccati problems")
    d.add_argument("dir")
    d.add_argument("bench_json")
    d.add_argument("--out")
    d.set_defaults(run=dense)
    r = sub.add_parser("rail", help="plain SciPy LR-ADI against covprop lyap --b on the rail")
    r.add_argument("rail_dir")
    r.add_argument("covprop")
    r.add_argument("--sizes", default="1357,5177,20209")
    r.add_argument("--radi", action="store_true")
    r.add_argument("--bench", help="covprop-bench, for the library's CPU time")
    r.add_argument("--baseline-bench", help="a second covprop-bench (e.g. the main branch's), "
                   "timed interleaved with --bench")
    r.add_argument("--repetitions", type=int, default=1,
                   help="interleaved repetitions per size; the minimum is reported")
    r.add_argument("--out")
    r.set_defaults(run=rail)
    args = p.parse_args()
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
