# Type stubs of the covprop package (docs/python.md).
from typing import Any, Callable, Literal, Optional, Sequence

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
Array = npt.NDArray[np.float64]
Kind = Literal["continuous", "discrete"]

__version__: str

class CovpropError(RuntimeError):
    summary: Any
    status: str
    def __init__(self, what: str, summary: Any) -> None: ...

class CancellationToken:
    def __init__(self) -> None: ...
    def cancel(self) -> None: ...
    @property
    def cancelled(self) -> bool: ...

class _Summary:
    @property
    def status(self) -> str: ...
    @property
    def message(self) -> str: ...
    @property
    def warnings(self) -> list[str]: ...
    def brief_report(self) -> str: ...

class LyapunovSummary(_Summary):
    kind: str
    method: str
    n: int
    generalized: bool
    symmetric_q: bool
    stable: bool
    is_covariance: bool
    relative_residual: float
    iterations: int
    refinement_steps: int
    seconds: float
    sep_estimate: float
    rcond_estimate: float
    offending_eigenvalues: list[tuple[complex, complex]]
    eigenvalues: npt.NDArray[np.complex128]
    def full_report(self) -> str: ...

class LowRankSummary(_Summary):
    kind: str
    method: str
    n: int
    m: int
    generalized: bool
    symmetric: bool
    factorization: str
    iterations: int
    rank: int
    columns_before_compression: int
    factorizations: int
    residual_history: list[float]
    shifts: list[complex]
    relative_residual: float
    rhs_relative_residual: float
    exact_residual: bool
    residual_by_identity: bool
    ritz_values: list[complex]
    seconds_shifts: float
    seconds_iteration: float
    seconds_factorization: float
    seconds_compression: float
    seconds_residual: float
    seconds: float
    def full_report(self) -> str: ...

class RiccatiSummary(_Summary):
    kind: str
    method: str
    n: int
    p: int
    generalized: bool
    cross_covariance: bool
    relative_residual: float
    iterations: int
    refinement_steps: int
    extended_residual: bool
    seconds: float
    rcond_estimate: float
    forward_error_bound: float
    closed_loop_eigenvalues: npt.NDArray[np.complex128]
    spectral_abscissa: float
    spectral_radius: float
    modes: list[dict[str, Any]]
    gain: Optional[Array]
    posterior: Optional[Array]
    def full_report(self) -> str: ...

class LowRankRiccatiSummary(_Summary):
    n: int
    m: int
    p: int
    generalized: bool
    symmetric: bool
    factorization: str
    iterations: int
    rank: int
    columns_before_compression: int
    factorizations: int
    residual_history: list[float]
    shifts: list[complex]
    ritz_values: list[complex]
    relative_residual: float
    rhs_relative_residual: float
    exact_residual: bool
    seconds: float
    def full_report(self) -> str: ...

class DiscretizationSummary(_Summary):
    method: str
    taylor_order: int
    seconds: float
    squarings: int
    symmetry_defect: float
    phi_error: float
    qd_error: float
    blocks: int
    exponentials: int

class PropagationSummary(_Summary):
    method: str
    steps: int
    seconds: float
    seconds_per_step: float
    symmetric: bool
    relative_asymmetry: float
    block_sizes: list[int]

class UpdateSummary(_Summary):
    seconds: float

class AnalysisSummary(_Summary):
    method: str
    duration: float
    dt: float
    steps: int
    steps_done: int
    record_stride: int
    budget_stride: int
    state_names: list[str]
    state_units: list[str]
    navigation_states: list[int]
    consider_states: list[int]
    budget_check: float
    relative_residual: float
    discretizations: int
    discretize_seconds: float
    seconds: float
    seconds_per_step: float
    updates: dict[str, dict[str, int]]
    apply_updates: bool

class ModelSteadyStateSummary(_Summary):
    kind: str
    method: str
    steady_states: list[int]
    unsteady_states: list[int]
    P: Array
    sigma: Array
    correlations: list[tuple[int, int, float]]
    relative_residual: float
    seconds: float
    complete: bool

class FilterSteadyStateResult:
    solved: bool
    status: str
    message: str
    steady_states: list[int]
    unsteady_states: list[int]
    P_prior: Array
    P_posterior: Array
    sigma_prior: Array
    sigma_posterior: Array
    K: Array
    riccati: RiccatiSummary

class FilterSteadyStateSummary(_Summary):
    dt: float
    state_names: list[str]
    measurement_names: list[str]
    continuous: FilterSteadyStateResult
    discrete: FilterSteadyStateResult
    seconds: float
    complete: bool

class OutputSpectrumSummary(_Summary):
    kind: str
    output: str
    units: str
    white_noise_psd: float
    omega_min: float
    omega_max: float
    omega: Array
    psd: Array
    steady_state: bool
    tau: Array
    autocorrelation: Array
    variance: float

class MonteCarloSums:
    runs: int
    steps: list[int]
    def merge(self, other: MonteCarloSums) -> None: ...

class MonteCarloSummary(_Summary):
    runs: int
    confidence: float
    variances_checked: int
    variances_outside: int
    means_outside: int
    nees_checked: int
    nees_outside: int
    seconds: float
    sums: MonteCarloSums

class Model:
    name: str
    description: str
    source: str
    text: str
    discrete: bool
    default_dt: Optional[float]
    default_duration: Optional[float]
    num_states: int
    F: Array
    G: Array
    Qc: Array
    H: Array
    R: Array
    P0: Array
    state_names: list[str]
    state_units: list[str]
    noise_names: list[str]
    output_names: list[str]
    output_units: list[str]
    blocks: list[dict[str, Any]]
    measurements: list[dict[str, Any]]

class AnalysisResult:
    times: Array
    sigma: Array
    record_kinds: list[str]
    state_names: list[str]
    state_units: list[str]
    budget_times: Array
    budget: Array
    budget_sources: list[str]
    P: Array
    summary: AnalysisSummary
    def index(self, state: str) -> int: ...
    def sigma_of(self, state: str) -> Array: ...
    @property
    def final_sigma(self) -> dict[str, float]: ...
    def brief_report(self) -> str: ...

class MonteCarloResult:
    times: Array
    steps: list[int]
    rank: list[int]
    nees: Array
    nees_lower: Array
    nees_upper: Array
    propagated_variance: Array
    ensemble_variance: Array
    variance_lower: Array
    variance_upper: Array
    ensemble_mean: Array
    mean_bound: Array
    summary: MonteCarloSummary
    sums: MonteCarloSums

class Predictor:
    def __init__(self, Phi: ArrayLike, Qd: ArrayLike, block_sizes: Sequence[int] = ...,
                 num_threads: int = ...) -> None: ...
    @property
    def dim(self) -> int: ...
    def predict(self, P: ArrayLike, steps: int = ..., check: bool = ...) -> Array: ...

class JosephUpdater:
    def __init__(self) -> None: ...
    def update(self, P: ArrayLike, H: ArrayLike, R: ArrayLike,
               check: bool = ...) -> tuple[Array, UpdateSummary]: ...
    @property
    def gain(self) -> Array: ...
    @property
    def innovation_covariance(self) -> Array: ...

def solve_lyapunov(A: ArrayLike, Q: ArrayLike, kind: Kind = ..., method: str = ..., *,
                   E: Optional[ArrayLike] = ..., check: bool = ...,
                   **options: Any) -> tuple[Array, LyapunovSummary]: ...
def lyap(kind: Kind, A: ArrayLike, Q: ArrayLike, **kwargs: Any) -> tuple[Array, LyapunovSummary]: ...
def solve_lyapunov_factor(A: ArrayLike, B: ArrayLike, kind: Kind = ..., method: str = ..., *,
                          E: Optional[ArrayLike] = ..., check: bool = ...,
                          **options: Any) -> tuple[Array, LyapunovSummary]: ...
def solve_lyapunov_low_rank(A: Any, B: ArrayLike, kind: Kind = ..., *, E: Any = ...,
                            check: bool = ..., cancel: Optional[CancellationToken] = ...,
                            **options: Any) -> tuple[Array, LowRankSummary]: ...
def solve_riccati(A: ArrayLike, C: ArrayLike, Q: ArrayLike, R: ArrayLike, kind: Kind = ...,
                  method: str = ..., *, S: Optional[ArrayLike] = ..., E: Optional[ArrayLike] = ...,
                  check: bool = ..., **options: Any) -> tuple[Array, RiccatiSummary]: ...
def riccati(kind: Kind, A: ArrayLike, C: ArrayLike, Q: ArrayLike, R: ArrayLike,
            **kwargs: Any) -> tuple[Array, RiccatiSummary]: ...
def solve_riccati_low_rank(A: Any, B: ArrayLike, C: ArrayLike, R: ArrayLike, kind: Kind = ...,
                           *, E: Any = ..., check: bool = ...,
                           **options: Any) -> tuple[Array, LowRankRiccatiSummary]: ...
def discretize(F: ArrayLike, Qc: ArrayLike, dt: float, G: Optional[ArrayLike] = ..., *,
               method: str = ..., check: bool = ..., return_summary: bool = ...,
               **options: Any) -> Any: ...
def propagate(Phi: ArrayLike, Qd: ArrayLike, P0: ArrayLike, steps: int, *, method: str = ...,
              block_sizes: Sequence[int] = ..., num_threads: int = ...,
              cancel: Optional[CancellationToken] = ...,
              check: bool = ...) -> tuple[Array, PropagationSummary]: ...
def joseph_update(P: ArrayLike, H: ArrayLike, R: ArrayLike,
                  check: bool = ...) -> tuple[Array, Array, UpdateSummary]: ...
def relative_residual(kind: Kind, A: ArrayLike, Q: ArrayLike, P: ArrayLike,
                      E: Optional[ArrayLike] = ...) -> float: ...
def riccati_relative_residual(kind: Kind, A: ArrayLike, C: ArrayLike, Q: ArrayLike,
                              R: ArrayLike, P: ArrayLike, S: Optional[ArrayLike] = ...,
                              E: Optional[ArrayLike] = ...) -> float: ...
def status_names() -> list[str]: ...
def load_model(path: Any) -> Model: ...
def load_model_string(text: str, source: str = ...) -> Model: ...
def analyze(model: Any, duration: Optional[float] = ..., dt: Optional[float] = ..., *,
            record_interval: float = ..., error_budget: bool = ...,
            budget_every_records: int = ..., apply_updates: bool = ...,
            consider_states: Sequence[str] = ..., num_threads: int = ...,
            cancel: Optional[CancellationToken] = ..., check: bool = ...) -> AnalysisResult: ...
def steady_state(model: Any, *, top_correlations: int = ..., num_threads: int = ...,
                 check: bool = ...) -> ModelSteadyStateSummary: ...
def filter_steady_state(model: Any, measurements: Optional[Sequence[dict[str, Any]]] = ...,
                        dt: float = ..., *, continuous: bool = ..., discrete: bool = ...,
                        riccati_method: str = ..., num_threads: int = ..., check: bool = ...,
                        **riccati_options: Any) -> FilterSteadyStateSummary: ...
def output_spectrum(model: Any, output: str = ..., *, omega_min: float = ...,
                    omega_max: float = ..., points: int = ..., tau_max: float = ...,
                    check: bool = ...) -> OutputSpectrumSummary: ...
psd = output_spectrum
def simulate(model: Any, runs: int = ..., duration: Optional[float] = ...,
             dt: Optional[float] = ..., *, seed: int = ..., first_run: int = ...,
             record_every: int = ..., confidence: float = ..., rank_tolerance: float = ...,
             num_threads: int = ..., cancel: Optional[CancellationToken] = ...,
             check: bool = ...) -> MonteCarloResult: ...
def merge_monte_carlo(model: Any, shards: Sequence[Any], duration: Optional[float] = ...,
                      dt: Optional[float] = ..., *, seed: int = ..., record_every: int = ...,
                      confidence: float = ..., rank_tolerance: float = ...,
                      check: bool = ...) -> MonteCarloResult: ...

# Allan variance (python/covprop/_allan.py, docs/python.md#allan-variance)
AllanKind = Literal["rate", "increment"]

class AllanTerm:
    def __init__(self, kind: str, value: Sequence[float]) -> None: ...
    @property
    def kind(self) -> str: ...
    @property
    def value(self) -> list[float]: ...
    @property
    def uncertainty(self) -> list[float]: ...
    @property
    def lower(self) -> list[float]: ...
    @property
    def upper(self) -> list[float]: ...

class AllanTheorySummary(_Summary):
    method: str
    seconds: float
    points: int
    tau: Array
    avar: Array
    adev: Array
    stationary: npt.NDArray[np.bool_]

class AllanDataSummary(_Summary):
    method: str
    seconds: float
    samples: int
    sample_period: float
    axis_names: list[str]
    axes: list[str]
    points: int
    m: npt.NDArray[np.int64]
    tau: Array
    avar: Array
    lower: Array
    upper: Array
    edf: Array
    alpha: npt.NDArray[np.int32]

class AllanFitSummary(_Summary):
    method: str
    seconds: float
    terms: list[AllanTerm]
    interval_z: float
    chi2: float
    dof: int
    reduced_chi2: float
    inside_fraction: float
    iterations: int
    avar: Array

class AllanDeviationResult:
    summary: AllanDataSummary
    tau: Array
    m: npt.NDArray[np.int64]
    avar: Array
    adev: Array
    lower: Array
    upper: Array
    adev_lower: Array
    adev_upper: Array
    edf: Array
    alpha: npt.NDArray[np.int32]
    axis_names: list[str]
    axes: list[str]
    samples: int
    sample_period: float
    seconds: float
    points: int
    status: str
    message: str
    warnings: list[str]
    def index(self, axis: int | str) -> int: ...
    def brief_report(self) -> str: ...

class AllanFitResult:
    summary: AllanFitSummary
    terms: list[AllanTerm]
    tau: Array
    avar: Array
    adev: Array
    axis: str
    chi2: float
    dof: int
    reduced_chi2: float
    inside_fraction: float
    interval_z: float
    status: str
    message: str
    warnings: list[str]
    model_yaml: str
    @property
    def parameters(self) -> dict[str, float]: ...
    def intervals(self) -> dict[str, tuple[float, float]]: ...
    def table(self) -> str: ...
    def brief_report(self) -> str: ...

def log_tau_grid(tau_min: float, tau_max: float, points: int) -> list[float]: ...
def allan_model_variance(terms: Sequence[AllanTerm], tau: float) -> float: ...
def allan_theory(model: Any, output: Optional[str] = ..., tau: Optional[ArrayLike] = ..., *,
                 tau_min: float = ..., tau_max: float = ..., points: int = ...,
                 tolerance: float = ..., num_threads: int = ...,
                 check: bool = ...) -> AllanTheorySummary: ...
def allan_deviation(data: Any, rate: float, *, kind: AllanKind = ...,
                    tau: Optional[ArrayLike] = ..., points_per_octave: int = ...,
                    max_fraction: float = ..., confidence: float = ...,
                    columns: Optional[Sequence[int | str]] = ...,
                    names: Optional[Sequence[str]] = ..., raw_columns: int = ...,
                    engine: Literal["streaming", "phase-array"] = ..., num_threads: int = ...,
                    check: bool = ...) -> AllanDeviationResult: ...
def allan_fit(result_or_data: Any, kind: str = ..., *, axis: int | str = ...,
              rate: Optional[float] = ..., max_iterations: int = ..., scale_by_chi2: bool = ...,
              correlated: bool = ..., interval_z: float = ..., unit: str = ...,
              name: Optional[str] = ..., check: bool = ...,
              **deviation_options: Any) -> AllanFitResult: ...
