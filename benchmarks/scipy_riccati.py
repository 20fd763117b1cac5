#!/usr/bin/python3
"""SciPy side of the Riccati comparisons (docs/riccati.md#carex-and-darex).

    scipy_riccati.py collections DIR [--out FILE]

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


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("collections", help="CAREX/DAREX table from covprop-riccati-collections")
    c.add_argument("dir")
    c.add_argument("--out")
    c.set_defaults(run=collections)
    args = p.parse_args()
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
