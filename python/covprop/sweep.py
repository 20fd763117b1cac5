"""Parameter sweeps and Monte Carlo shards on a Dask cluster (docs/python.md#dask-sweeps).

    import covprop.sweep as sw
    table = sw.sweep(template, {"bias": [0.1, 1.0], "period": [1, 5]},
                     analyze_kwargs={"duration": 360.0, "dt": 0.1}, measure=my_measure)

Every grid point is one task: build the model (a ``model_factory(params)`` function, or a YAML
template whose ``${name}`` placeholders are replaced by the point's values), analyze it,
reduce the result to one row with ``measure(result, params) -> dict``. The rows come back in
grid order as one table (a pandas DataFrame when pandas is installed, else a list of dicts;
``as_records``/``as_structured`` convert). Tasks run on ``client`` (a dask.distributed
Client), on a new Client of ``scheduler`` (an address such as ``tcp://host:8786``), or by
default on a ``LocalCluster`` of 2 worker processes with 1 thread each on the loopback
interface; ``client="serial"`` runs them here, one after the other (the reference the tests
compare with). Each analysis runs with ``num_threads=1``: the workers are the parallelism.
"""

import contextlib
import itertools
import string

from . import _analysis

try:  # optional: the table is a DataFrame when pandas is there
    import pandas as _pd
except ImportError:  # pragma: no cover - depends on the machine
    _pd = None


def grid_points(grid):
    """The points of a grid: a dict {name: values} gives the Cartesian product (the last name
    varying fastest) as a list of dicts; a list of dicts is returned as it is."""
    if isinstance(grid, dict):
        names = list(grid)
        return [dict(zip(names, values)) for values in itertools.product(*grid.values())]
    return [dict(p) for p in grid]


def model_from_template(template, params, source="<sweep template>"):
    """The model of a YAML template with ``${name}`` placeholders set to ``params`` (every
    placeholder must have a value: a missing one is a ValueError)."""
    try:
        text = string.Template(template).substitute({k: repr(v) if isinstance(v, float) else v
                                                     for k, v in params.items()})
    except KeyError as e:
        raise ValueError(f"{source}: no value for placeholder ${{{e.args[0]}}}") from None
    return _analysis.load_model_string(text, source)


def final_sigma(result, params):
    """The default ``measure``: σ of every navigation state at the last record."""
    s = result.summary
    names = [s.state_names[i] for i in s.navigation_states] or s.state_names
    return {name: float(result.sigma[-1, result.index(name)]) for name in names}


def _build(model, params):
    if callable(model):
        return model(params)
    if isinstance(model, _analysis.Model):
        return model
    return model_from_template(model, params)


def _run_point(model, params, analyze_kwargs, measure):
    """One task: a row of the table (params, the measured values, status and seconds)."""
    kwargs = {"num_threads": 1, **(analyze_kwargs or {})}
    result = _analysis.analyze(_build(model, params), check=False, **kwargs)
    row = dict(params)
    row.update((measure or final_sigma)(result, params))
    row["status"] = result.summary.status
    row["seconds"] = result.summary.seconds
    return row


def _run_shard(model, first_run, runs, simulate_kwargs):
    kwargs = {"num_threads": 1, **(simulate_kwargs or {})}
    return _analysis.simulate(model, runs=runs, first_run=first_run, **kwargs).sums


@contextlib.contextmanager
def _client(client, scheduler, n_workers, threads_per_worker):
    if client is not None:
        yield client
        return
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler) as c:
            yield c
        return
    with LocalCluster(n_workers=n_workers, threads_per_worker=threads_per_worker,
                      processes=True, host="127.0.0.1", dashboard_address=None) as cluster, \
            Client(cluster) as c:
        yield c


def _map(function, argument_lists, client, scheduler, n_workers, threads_per_worker):
    if client == "serial":
        return [function(*args) for args in zip(*argument_lists)]
    with _client(client, scheduler, n_workers, threads_per_worker) as c:
        futures = c.map(function, *argument_lists, pure=False)
        return c.gather(futures)


def sweep(model, grid, *, analyze_kwargs=None, measure=None, client=None, scheduler=None,
          n_workers=2, threads_per_worker=1, table=True):
    """Analyzes ``model`` at every point of ``grid`` and returns one table, a row per point in
    grid order (see the module's documentation). ``model``: a function params -> Model, a YAML
    template string, or a Model (then the grid only labels the rows). ``analyze_kwargs`` go to
    covprop.analyze; ``measure(result, params) -> dict`` makes a row's values (default
    final_sigma). ``table=False`` returns the list of dicts."""
    points = grid_points(grid)
    n = len(points)
    rows = _map(_run_point, [[model] * n, points, [analyze_kwargs] * n, [measure] * n],
                client, scheduler, n_workers, threads_per_worker)
    return as_table(rows) if table else rows


def monte_carlo(model, runs, shards, *, client=None, scheduler=None, n_workers=2,
                threads_per_worker=1, **simulate_kwargs):
    """A Monte Carlo ensemble of ``runs`` runs in ``shards`` tasks (runs split evenly, in
    order), merged exactly: the same MonteCarloResult, bitwise, as
    ``covprop.simulate(model, runs, ...)`` in one process. ``simulate_kwargs``: duration, dt,
    seed, record_every, confidence, rank_tolerance."""
    m = _analysis._model(model)
    shards = max(1, min(int(shards), int(runs)))
    sizes = [runs // shards + (k < runs % shards) for k in range(shards)]
    firsts = [sum(sizes[:k]) for k in range(shards)]
    sums = _map(_run_shard, [[m] * shards, firsts, sizes, [simulate_kwargs] * shards],
                client, scheduler, n_workers, threads_per_worker)
    merge = {k: v for k, v in simulate_kwargs.items()
             if k in ("duration", "dt", "seed", "record_every", "confidence", "rank_tolerance")}
    return _analysis.merge_monte_carlo(m, sums, **merge)


def as_table(rows):
    """A pandas DataFrame of the rows when pandas is installed, else the list of dicts."""
    return _pd.DataFrame(rows) if _pd is not None else list(rows)


def as_records(table):
    """The rows of a table (DataFrame or list of dicts) as a list of dicts."""
    if _pd is not None and isinstance(table, _pd.DataFrame):
        return table.to_dict("records")
    return list(table)


def as_structured(table):
    """The rows as a NumPy structured array (numbers as float64, strings as objects)."""
    import numpy as np

    rows = as_records(table)
    if not rows:
        return np.zeros(0)
    names = list(rows[0])
    dtype = [(k, "f8" if isinstance(rows[0][k], (int, float)) else "O") for k in names]
    return np.array([tuple(r[k] for k in names) for r in rows], dtype=dtype)
