"""covprop: covariance propagation of linear stochastic systems, from Python.

The C++ library's solvers, models and analyses (docs/python.md)::

    import covprop
    P, s = covprop.solve_lyapunov(F, Q)                 # F P + P Fᵀ + Q = 0
    m = covprop.load_model("examples/models/ins69.yaml")
    r = covprop.analyze(m, duration=600.0, dt=0.01)     # r.times, r.sigma (k × n)

Bad input raises ValueError with the library's one-line message; a numerical failure raises
CovpropError carrying ``.summary`` (``check=False`` returns the summary instead). Long calls
release the GIL; Ctrl-C stops analyses, Monte Carlo runs, propagations and Allan variances.
"""

from . import _covprop
from ._allan import (AllanDeviationResult, AllanFitResult, AllanTerm, allan_deviation, allan_fit,
                     allan_theory)
from ._analysis import (AnalysisResult, Model, MonteCarloResult, analyze, filter_steady_state,
                        load_model, load_model_string, merge_monte_carlo, output_spectrum, psd,
                        simulate, steady_state)
from ._covprop import (AllanDataSummary, AllanFitSummary, AllanTheorySummary, AnalysisSummary, CancellationToken, DiscretizationSummary,
                       FilterSteadyStateSummary, LowRankRiccatiSummary, LowRankSummary,
                       LyapunovSummary, ModelSteadyStateSummary, MonteCarloSums,
                       MonteCarloSummary, OutputSpectrumSummary, PropagationSummary,
                       RiccatiSummary, UpdateSummary, relative_residual,
                       allan_model_variance, log_tau_grid, riccati_relative_residual,
                       status_names)
from ._errors import CovpropError
from ._solvers import (JosephUpdater, Predictor, discretize, joseph_update, lyap, propagate,
                       riccati, solve_lyapunov, solve_lyapunov_factor, solve_lyapunov_low_rank,
                       solve_riccati, solve_riccati_low_rank)

__version__ = "0.1.0"

__all__ = [
    "AllanDataSummary", "AllanDeviationResult", "AllanFitResult", "AllanFitSummary", "AllanTerm",
    "AllanTheorySummary", "allan_deviation", "allan_fit", "allan_model_variance", "allan_theory",
    "log_tau_grid",
    "AnalysisResult", "AnalysisSummary", "CancellationToken", "CovpropError",
    "DiscretizationSummary", "FilterSteadyStateSummary", "JosephUpdater", "LowRankRiccatiSummary",
    "LowRankSummary", "LyapunovSummary", "Model", "ModelSteadyStateSummary", "MonteCarloResult",
    "MonteCarloSums", "MonteCarloSummary", "OutputSpectrumSummary", "Predictor",
    "PropagationSummary", "RiccatiSummary", "UpdateSummary", "analyze", "discretize",
    "filter_steady_state", "joseph_update", "load_model", "load_model_string", "lyap",
    "merge_monte_carlo", "output_spectrum", "propagate", "psd", "relative_residual", "riccati",
    "riccati_relative_residual", "simulate", "solve_lyapunov", "solve_lyapunov_factor",
    "solve_lyapunov_low_rank", "solve_riccati", "solve_riccati_low_rank", "status_names",
    "steady_state",
]
