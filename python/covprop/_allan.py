"""The Allan variance: of a model output (theory), of recorded data, and a noise model fitted
to it (docs/allan.md, docs/python.md#allan-variance).

Thin wrappers over covprop._covprop (python/src/bind_analysis.cpp, allan_source.hpp).
"""

import os

import numpy as np

from . import _covprop as _c
from ._analysis import _model
from ._errors import _check

AllanTerm = _c.AllanTerm


def allan_theory(model, output=None, tau=None, *, tau_min=0.01, tau_max=1e4, points=50,
                 tolerance=1e-9, num_threads=0, check=True):
    """The exact theoretical Allan variance of one model output (``covprop allan MODEL.yaml``):
    AVAR(τ) of ``output`` (an output name, else a state name; None: the model's first output)
    at ``tau`` (seconds; None: ``points`` log-spaced from ``tau_min`` to ``tau_max``, the CLI's
    grid).

    ``model`` is a Model or a path. Returns an ``AllanTheorySummary`` with ``tau``, ``avar``,
    ``adev`` arrays and ``stationary`` (per τ; where False ``avar`` is NaN and the status is
    ``not-applicable``, which raises CovpropError unless ``check=False``). The GIL is released;
    Ctrl-C stops it (KeyboardInterrupt).
    """
    m = _model(model)
    if output is None:
        if not m.output_names:
            raise ValueError(f"allan_theory: {m.source}: the model has no outputs: give output")
        output = m.output_names[0]
    grid = _c.log_tau_grid(float(tau_min), float(tau_max), int(points)) if tau is None \
        else [float(t) for t in np.atleast_1d(np.asarray(tau, dtype=float))]
    s = _c._allan_theory(m, str(output), grid, float(tolerance), int(num_threads))
    return _check("allan_theory", s, check)


class AllanDeviationResult:
    """The result of allan_deviation(): per axis a and averaging time i.

    Attributes: ``tau`` (k,) seconds; ``m`` (k,) averaging factors; ``avar``, ``adev``,
    ``lower``, ``upper`` (chi-square bounds on avar at ``confidence``), ``adev_lower``,
    ``adev_upper`` (their square roots), ``edf`` (equivalent degrees of freedom), ``alpha``
    (the noise exponent used for them), each (axes × k), also for one axis; ``axis_names``
    (``axes``, as in the CLI JSON); ``samples``, ``sample_period``, ``seconds``, ``status``,
    ``warnings`` and ``summary`` (the ``AllanDataSummary``, which allan_fit() reads).
    """

    def __init__(self, summary):
        self.summary = s = summary
        self.tau, self.m = s.tau, s.m
        self.avar, self.lower, self.upper, self.edf, self.alpha = \
            s.avar, s.lower, s.upper, s.edf, s.alpha
        self.adev = np.sqrt(self.avar)
        self.adev_lower, self.adev_upper = np.sqrt(self.lower), np.sqrt(self.upper)
        self.axis_names = self.axes = s.axis_names
        self.samples, self.sample_period, self.seconds = s.samples, s.sample_period, s.seconds
        self.points = len(self.tau)
        self.status, self.message, self.warnings = s.status, s.message, s.warnings

    def index(self, axis):
        """Row of an axis (its name or its index) in the arrays."""
        if isinstance(axis, str):
            if axis not in self.axis_names:
                raise ValueError(f"allan: no axis named '{axis}' (axes {self.axis_names})")
            return self.axis_names.index(axis)
        axis = int(axis)
        if not 0 <= axis < len(self.axis_names):
            raise ValueError(f"allan: axis {axis} is out of range ({len(self.axis_names)} axes)")
        return axis

    def brief_report(self):
        """One line."""
        return self.summary.brief_report()

    def __repr__(self):
        return f"<AllanDeviationResult {self.summary.brief_report()}>"


def allan_deviation(data, rate, *, kind="rate", tau=None, points_per_octave=1, max_fraction=0.25,
                    confidence=0.683, columns=None, names=None, raw_columns=0,
                    engine="streaming", num_threads=0, check=True):
    """The overlapping Allan deviation of recorded data (``covprop allan DATA --rate HZ``).

    ``data``: a NumPy array (N,) or (N, axes ≤ 6) of samples, or a path to a CSV file or, with
    ``raw_columns=K``, a raw little-endian float32 file of K columns per row (as the CLI).
    ``rate``: the sample rate in Hz. ``kind``: ``"rate"`` samples or ``"increment"`` samples
    (the rate integrated over each sample). ``tau``: averaging times in seconds (each rounded
    to a multiple of the sample period), None: the octave grid up to ``max_fraction`` of the
    record (``points_per_octave`` > 1: denser). ``columns``: for a file, the axis columns (indices
    or header names; None: all but the first); for an array, indices of its columns (read in
    place, no copy; None: all). ``names``: the axes' names of an array (default ``y`` or ``col0``, ``col1``, ...).

    Arrays are read without a copy when they are float32 (mapped in place, like a raw file:
    the streaming engine's memory does not grow with N) or float64 (read block by block; the
    library holds the phase, 8 (N + 1) bytes per axis), with any non-negative strides; other
    dtypes and reversed strides are converted to float64 once. Returns an
    ``AllanDeviationResult``. Bad input (rate ≤ 0, a NaN sample, a 3-D array, an unknown
    kind, ...) raises ValueError; Ctrl-C stops it (KeyboardInterrupt). GIL released.
    """
    tau = [] if tau is None else [float(t) for t in np.atleast_1d(np.asarray(tau, dtype=float))]
    if isinstance(data, (str, os.PathLike)):
        if names is not None:
            raise ValueError("allan_deviation: names are for arrays (a file's come from its header)")
        array, path = None, os.fspath(data)
        cols = [] if columns is None else [str(c) for c in columns]
    else:
        array, path = data, ""
        cols = [] if columns is None else [str(int(c)) for c in columns]
    names = [] if names is None else [str(n) for n in names]
    s = _c._allan_data(array, path, int(raw_columns), cols, names, float(rate), str(kind), tau,
                       int(points_per_octave), float(max_fraction), float(confidence),
                       int(num_threads), str(engine))
    _check("allan_deviation", s, check)
    return AllanDeviationResult(s)


class AllanFitResult:
    """The result of allan_fit(): ``terms`` (``AllanTerm`` list: ``kind``, ``value``,
    ``uncertainty``, ``lower``, ``upper``, SI units: q in unit² s (white) or unit²/s (rrw),
    gm ``[sigma, tau_c]``), ``parameters`` ({"white.q": value, "gm.sigma": ..., ...}),
    ``tau`` and ``avar`` / ``adev`` (the fitted model on the data's τ), ``chi2``, ``dof``,
    ``reduced_chi2``, ``inside_fraction`` (goodness of fit), ``model_yaml`` (the fitted model in
    the model-file format, load it with ``load_model_string``), ``axis``, ``summary``."""

    _names = {"white": ("q",), "gm": ("sigma", "tau_c"), "rrw": ("q",), "quant": ("Q",),
              "ramp": ("R",)}

    def __init__(self, summary, data, axis, model_yaml):
        self.summary = s = summary
        self.terms = s.terms
        self.tau = data.tau
        self.avar = s.avar
        self.adev = np.sqrt(self.avar)
        self.axis = data.axis_names[axis]
        self.chi2, self.dof, self.reduced_chi2 = s.chi2, s.dof, s.reduced_chi2
        self.inside_fraction, self.interval_z = s.inside_fraction, s.interval_z
        self.status, self.message, self.warnings = s.status, s.message, s.warnings
        self.model_yaml = model_yaml

    def _rows(self):
        gm = 0
        for t in self.terms:
            label = t.kind
            if t.kind == "gm":
                gm += 1
                label = "gm" if gm == 1 else f"gm{gm}"
            for k, name in enumerate(self._names[t.kind]):
                lo = t.lower[k] if k < len(t.lower) else float("nan")
                hi = t.upper[k] if k < len(t.upper) else float("nan")
                yield f"{label}.{name}", t.value[k], t.uncertainty[k], lo, hi

    @property
    def parameters(self):
        """{"white.q": value, "gm.sigma": value, "gm.tau_c": value, "rrw.q": value, ...}."""
        return {name: value for name, value, _, _, _ in self._rows()}

    def intervals(self):
        """{parameter: (lower, upper)}: the profile-likelihood intervals at ``interval_z``."""
        return {name: (lo, hi) for name, _, _, lo, hi in self._rows()}

    def table(self):
        """The parameters as text: name, value, standard uncertainty, interval."""
        lines = [f"{'parameter':<10} {'value':>12} {'± std':>11}   interval (z = {self.interval_z:g})"]
        for name, v, u, lo, hi in self._rows():
            lines.append(f"{name:<10} {v:12.5g} {u:11.3g}   [{lo:.5g}, {hi:.5g}]")
        return "\n".join(lines)

    def brief_report(self):
        """One line."""
        return self.summary.brief_report()

    def __repr__(self):
        return f"<AllanFitResult {self.axis}: {self.summary.brief_report()}>"


def allan_fit(result_or_data, kind="gyro", *, axis=0, rate=None, max_iterations=200,
              scale_by_chi2=True, correlated=True, interval_z=3.0, unit="rad/s", name=None,
              check=True, **deviation_options):
    """Fits a noise model to an Allan curve (``covprop allan DATA --fit KIND``, docs/allan.md#fit).

    ``result_or_data``: an AllanDeviationResult, or data for allan_deviation() (then ``rate``
    and ``deviation_options`` go to it). ``kind``: ``gyro`` / ``accel`` (white, gm, rrw),
    ``gyro+quant``, or terms ``"white,gm,gm2,rrw,quant,ramp"``. ``axis``: an axis name or
    index. ``unit`` and ``name`` (default ``fitted_<axis>``) are for ``model_yaml``. Returns an
    ``AllanFitResult``; a fit that did not converge raises CovpropError unless ``check=False``.
    """
    data = result_or_data
    if not isinstance(data, AllanDeviationResult):
        if rate is None:
            raise ValueError("allan_fit: rate is required for data")
        data = allan_deviation(data, rate, **deviation_options)
    elif deviation_options or rate is not None:
        raise TypeError("allan_fit: rate and deviation options are for data, not a result")
    a = data.index(axis)
    s = _c._allan_fit(data.summary, a, str(kind), int(max_iterations), bool(scale_by_chi2),
                      bool(correlated), float(interval_z))
    yaml = _c._allan_fit_yaml(s, name or f"fitted_{data.axis_names[a]}", str(unit))
    r = AllanFitResult(s, data, a, yaml)
    _check("allan_fit", s, check)
    return r
