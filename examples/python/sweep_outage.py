#!/usr/bin/env python3
"""Trade study on Dask: horizontal position σ after a 60 s GNSS outage of the 69-state INS
(examples/models/ins69_gnss.yaml) against gyro bias instability and GNSS fix rate.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/sweep_outage.py [--out F.png]
        [--scheduler tcp://HOST:8786 | --serial] [--timing] [--dt 0.1]

Default: a LocalCluster of 2 worker processes (1 thread each). Writes the table to stdout
and the plot (matplotlib, Agg) to --out. --timing runs the sweep serially too and prints
both wall times (docs/python.md#dask-sweeps).
"""

import argparse
import math
import pathlib
import re
import sys
import time

import covprop
import covprop.sweep as sw

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUTAGE_START, OUTAGE = 300.0, 60.0


def template():
    """ins69_gnss.yaml with the gyro drift as a Gauss-Markov bias instability ${bias} (deg/h,
    600 s) and the fix period ${period}; one outage of 60 s from t = 300 s."""
    text = (ROOT / "examples" / "models" / "ins69_gnss.yaml").read_text()
    text = re.sub(r"drift: *\{[^}]*\}",
                  "drift: {process: gauss_markov, bias_instability_deg_per_h: ${bias}, tau_s: 600}",
                  text)
    text = re.sub(r"period: *1\.0", "period: ${period}", text)
    t0, t1 = OUTAGE_START - 0.05, OUTAGE_START + OUTAGE - 0.05
    return re.sub(r"outages: *\[\[[^]]*\]\]", f"outages: [[{t0}, {t1}]]", text)


def after_outage(result, params):
    """Horizontal position σ at the first fix after the outage (its predicted record)."""
    t_end = OUTAGE_START + OUTAGE - 0.05
    k = next(i for i, (t, kind) in enumerate(zip(result.times, result.record_kinds))
             if kind == "predicted" and t > t_end)
    n, e = result.index("nav.r.N"), result.index("nav.r.E")
    return {"time": float(result.times[k]),
            "sigma_horizontal": math.hypot(result.sigma[k, n], result.sigma[k, e])}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="sweep_outage.png")
    p.add_argument("--scheduler", help="address of a running Dask scheduler")
    p.add_argument("--serial", action="store_true", help="no Dask: one point after the other")
    p.add_argument("--timing", action="store_true", help="also run serially and compare")
    p.add_argument("--dt", type=float, default=0.1)
    args = p.parse_args(argv)

    grid = {"bias": [0.01, 0.03, 0.1, 0.3, 1.0, 3.0], "period": [0.5, 1.0, 2.0, 5.0]}
    kw = {"duration": OUTAGE_START + OUTAGE + 10.0, "dt": args.dt, "record_interval": args.dt}
    run = lambda client: sw.sweep(template(), grid, analyze_kwargs=kw, measure=after_outage,
                                  client=client, scheduler=args.scheduler, table=False)
    if args.serial:
        t0 = time.perf_counter()
        rows = run("serial")
        print(f"serial: {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    else:
        from dask.distributed import Client, LocalCluster

        t0 = time.perf_counter()
        if args.scheduler:
            client_cm = Client(args.scheduler)
        else:
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None)
            client_cm = Client(cluster)
        with client_cm as client:
            t1 = time.perf_counter()
            rows = run(client)
            t2 = time.perf_counter()
        print(f"dask: {t2 - t1:.2f} s (+ {t1 - t0:.2f} s starting the cluster)", file=sys.stderr)
        if args.timing:
            t3 = time.perf_counter()
            serial = run("serial")
            t4 = time.perf_counter()
            strip = lambda rs: [{k: v for k, v in r.items() if k != "seconds"} for r in rs]
            same = strip(serial) == strip(rows)
            print(f"serial: {t4 - t3:.2f} s; dask / serial = {(t2 - t1) / (t4 - t3):.2f} "
                  f"(results {'identical' if same else 'DIFFERENT'})", file=sys.stderr)

    print("bias_deg_per_h,gnss_period_s,sigma_horizontal_m")
    for r in rows:
        print(f"{r['bias']},{r['period']},{r['sigma_horizontal']:.6g}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for period in grid["period"]:
        pts = [(r["bias"], r["sigma_horizontal"]) for r in rows if r["period"] == period]
        ax.loglog(*zip(*pts), marker="o", label=f"GNSS every {period:g} s")
    ax.set_xlabel("gyro bias instability [deg/h]")
    ax.set_ylabel(f"horizontal position σ after a {OUTAGE:g} s outage [m]")
    ax.set_title("ins69: position error after a GNSS outage")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
