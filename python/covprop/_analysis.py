"""Model files and analyses: load_model, analyze, steady states, spectra, Monte Carlo.

Thin wrappers over covprop._covprop (python/src/bind_analysis.cpp); docs/python.md.
"""

import pickle

from . import _covprop as _c
from ._errors import _check, _options

Model = _c.Model


def load_model(path):
    """Loads a YAML model file (docs/model-files.md) into a ``Model``: ``F``, ``G``, ``Qc``,
    ``H``, ``R``, ``P0`` (NumPy arrays; ``scipy.sparse.csc_matrix(m.F)`` for sparse use),
    ``state_names``, ``noise_names``, ``output_names``, ``measurements``, ``default_dt``, ...

    A bad file raises ValueError with ``FILE:LINE: key 'PATH': problem``. Models pickle (their
    YAML text travels), so they can be sent to Dask workers.
    """
    return _c._load_model(str(path))


def load_model_string(text, source="<model>"):
    """Loads a model from YAML text; ``source`` names it in error messages."""
    return _c._load_model_string(text, source)


def _model(model):
    return model if isinstance(model, Model) else load_model(model)


class AnalysisResult:
    """The result of analyze(): σ of every state over time, the error budget, the final P.

    Attributes: ``times`` (k,), ``sigma`` (k × n, state units), ``record_kinds`` (k strings:
    ``propagated``, ``predicted``, ``updated``), ``state_names``, ``state_units``,
    ``budget_times`` (b,), ``budget`` (b × n × sources: the variance each state owes to each
    source), ``budget_sources`` (names), ``P`` (n × n after the last step) and ``summary``
    (an ``AnalysisSummary``: ``status``, ``steps``, ``seconds``, ``updates``, ...).
    """

    def __init__(self, d):
        self.times = d["times"]
        self.sigma = d["sigma"]
        self.record_kinds = d["record_kinds"]
        self.budget_times = d["budget_times"]
        self.budget = d["budget"]
        self.budget_sources = d["budget_sources"]
        self.P = d["P"]
        self.summary = d["summary"]
        self.state_names = self.summary.state_names
        self.state_units = self.summary.state_units

    def index(self, state):
        """Column of a state name in ``sigma``."""
        return self.state_names.index(state)

    def sigma_of(self, state):
        """σ of one state over time, (k,)."""
        return self.sigma[:, self.index(state)]

    @property
    def final_sigma(self):
        """{state name: σ at the last record} (the JSON's ``final_sigma``)."""
        return dict(zip(self.state_names, self.sigma[-1])) if len(self.times) else {}

    def brief_report(self):
        """One line."""
        return self.summary.brief_report()

    def __repr__(self):
        return f"<AnalysisResult {len(self.times)} records x {len(self.state_names)} states: " \
               f"{self.summary.brief_report()}>"


def analyze(model, duration=None, dt=None, *, record_interval=0.0, error_budget=True,
            budget_every_records=0, apply_updates=True, consider_states=(), num_threads=0,
            cancel=None, check=True):
    """The covariance analysis of ``covprop analyze`` (docs/analysis.md): propagates P0 over
    ``duration`` seconds in steps of ``dt`` (None: the model file's ``duration:`` / ``dt:``),
    applying the file's measurements unless ``apply_updates=False``.

    ``model`` is a Model or a path. Returns an ``AnalysisResult``. Ctrl-C stops the run
    (KeyboardInterrupt); ``cancel`` (a CancellationToken) stops it from another thread with
    status ``cancelled``, which raises CovpropError unless ``check=False``. The GIL is
    released while it runs.
    """
    m = _model(model)
    d = _c._analyze(m, float(duration or 0.0), float(dt or 0.0), float(record_interval),
                    bool(error_budget), int(budget_every_records), bool(apply_updates),
                    list(consider_states), int(num_threads), cancel)
    r = AnalysisResult(d)
    _check("analyze", r.summary, check)
    return r


def steady_state(model, *, top_correlations=5, num_threads=0, check=True):
    """The steady-state covariance of a model (``covprop steady``): ``P`` over
    ``steady_states``, ``sigma``, ``unsteady_states``, ``correlations``. Returns a
    ``ModelSteadyStateSummary``; states without a steady state are not a failure (see
    ``complete``)."""
    s = _c._model_steady_state(_model(model), int(top_correlations), int(num_threads))
    return _check("steady_state", s, check)


def filter_steady_state(model, measurements=None, dt=0.0, *, continuous=True, discrete=True,
                        riccati_method="auto", num_threads=0, check=True, **riccati_options):
    """The steady-state Kalman filter of a model: a priori / a posteriori covariance, σ and
    gain of the continuous filter and of the discrete one at ``dt`` (0: the file's ``dt:``).

    ``measurements``: None for the model file's, else a list of dicts
    ``{"name": str, "states": {state name: coefficient}, "sigma": σ per sample}``. Riccati
    keywords are fields of ``RiccatiOptions``. Returns a ``FilterSteadyStateSummary``.
    """
    o = _options(_c.RiccatiOptions, "filter_steady_state", riccati_options,
                 method=riccati_method)
    s = _c._filter_steady_state(_model(model), measurements, float(dt), bool(continuous),
                                bool(discrete), o, int(num_threads))
    return _check("filter_steady_state", s, check)


def output_spectrum(model, output="", *, omega_min=0.0, omega_max=0.0, points=200, tau_max=0.0,
                    check=True):
    """PSD Ψ(ω) and autocorrelation ψ(τ) of one output or state (``covprop psd``); empty
    ``output``: the first output (else the first state). Returns an ``OutputSpectrumSummary``
    with ``omega``, ``psd``, ``tau``, ``autocorrelation`` arrays."""
    s = _c._output_spectrum(_model(model), output, float(omega_min), float(omega_max),
                            int(points), float(tau_max))
    return _check("output_spectrum", s, check)


psd = output_spectrum


class MonteCarloResult:
    """The result of simulate(): per recorded step ``times``, ``steps``, and (records × n)
    arrays ``propagated_variance``, ``ensemble_variance``, ``variance_lower``,
    ``variance_upper``, ``ensemble_mean``, ``mean_bound``; ``nees``, ``nees_lower``,
    ``nees_upper``, ``rank``; ``summary`` (a ``MonteCarloSummary``) and ``sums`` (the
    mergeable sums, for shards)."""

    _fields = ("times", "steps", "rank", "nees", "nees_lower", "nees_upper",
               "propagated_variance", "ensemble_variance", "variance_lower", "variance_upper",
               "ensemble_mean", "mean_bound")

    def __init__(self, d):
        for f in self._fields:
            setattr(self, f, d[f])
        self.summary = d["summary"]
        self.sums = self.summary.sums

    def __repr__(self):
        return f"<MonteCarloResult {self.summary.brief_report()}>"


def _mc_times(m, duration, dt):
    dt = dt if dt is not None else m.default_dt
    duration = duration if duration is not None else m.default_duration
    if dt is None or duration is None:
        raise ValueError("simulate: dt and duration are required (the model file has none)")
    return float(dt), float(duration)


def simulate(model, runs=100, duration=None, dt=None, *, seed=1, first_run=0, record_every=1,
             confidence=0.99, rank_tolerance=1e-10, num_threads=0, cancel=None, check=True):
    """Monte Carlo validation (``covprop simulate``, docs/reliability.md): ``runs`` sample paths
    from run ``first_run`` of the ensemble ``seed``, compared with the propagated covariance.
    Shards (different ``first_run``) merge exactly: ``merge_monte_carlo``. Interruptible like
    analyze()."""
    m = _model(model)
    dt, duration = _mc_times(m, duration, dt)
    d = _c._simulate(m, dt, duration, int(runs), int(first_run), int(seed), int(record_every),
                     float(confidence), float(rank_tolerance), int(num_threads), cancel)
    r = MonteCarloResult(d)
    _check("simulate", r.summary, check)
    return r


def merge_monte_carlo(model, shards, duration=None, dt=None, *, seed=1, record_every=1,
                      confidence=0.99, rank_tolerance=1e-10, check=True):
    """Merges the ``sums`` of several simulate() shards (MonteCarloResult or MonteCarloSums)
    of the same ensemble into one MonteCarloResult, bitwise as one run of all their runs."""
    m = _model(model)
    dt, duration = _mc_times(m, duration, dt)
    shards = [getattr(s, "sums", s) for s in shards]
    if not shards:
        raise ValueError("merge_monte_carlo: no shards")
    total = pickle.loads(pickle.dumps(shards[0]))  # a copy: the shards stay as they are
    for s in shards[1:]:
        total.merge(s)
    d = _c._summarize(m, total, dt, duration, int(total.runs), int(seed), int(record_every),
                      float(confidence), float(rank_tolerance))
    r = MonteCarloResult(d)
    _check("merge_monte_carlo", r.summary, check)
    return r
