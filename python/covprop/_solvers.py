"""Solvers: Lyapunov/Stein, Riccati, discretization, propagation, predict and update.

Thin wrappers over covprop._covprop (python/src/bind_solvers.cpp) that turn keyword options
into the library's Options structs and a failed status into CovpropError. The equations and
residuals are those of docs/conventions.md; the Python specifics are in docs/python.md.
"""

from types import SimpleNamespace

from . import _covprop as _c
from ._errors import CovpropError, _check, _options


def solve_lyapunov(A, Q, kind="continuous", method="auto", *, E=None, check=True, **options):
    """Solves the Lyapunov (continuous) or Stein (discrete) equation for P.

    continuous: ``A P + P Aᵀ + Q = 0`` (with E: ``A P Eᵀ + E P Aᵀ + Q = 0``);
    discrete: ``P = A P Aᵀ + Q`` (with E: ``A P Aᵀ − E P Eᵀ + Q = 0``).

    ``method``: ``auto``, ``bartels-stewart``, ``hammarling``, ``smith``, ``doubling``,
    ``sign``, ``block-triangular``. Further keywords are fields of ``LyapunovOptions``
    (``tolerance``, ``refinement_steps``, ``num_threads``, ...), defaults as the CLI's.

    Returns ``(P, summary)`` (a ``LyapunovSummary``: ``status``, ``method``,
    ``relative_residual``, ...). Bad input raises ValueError; a failed solve raises
    CovpropError with ``.summary`` unless ``check=False``. The GIL is released while solving.
    """
    o = _options(_c.LyapunovOptions, "solve_lyapunov", options, method=method)
    P, s = _c._lyapunov(kind, A, Q, E, o)
    return P, _check("solve_lyapunov", s, check)


def lyap(kind, A, Q, **kwargs):
    """``covprop lyap KIND A Q``: the same as ``solve_lyapunov(A, Q, kind, ...)``."""
    return solve_lyapunov(A, Q, kind, **kwargs)


def solve_lyapunov_factor(A, B, kind="continuous", method="auto", *, E=None, check=True,
                          **options):
    """Solves for a factor L with ``P = L Lᵀ`` where ``Q = B Bᵀ`` (Hammarling for stable
    problems). Returns ``(L, summary)``; options and errors as solve_lyapunov."""
    o = _options(_c.LyapunovOptions, "solve_lyapunov_factor", options, method=method)
    L, s = _c._lyapunov_factor(kind, A, B, E, o)
    return L, _check("solve_lyapunov_factor", s, check)


def _csc(A):
    """A as a canonical CSC matrix (sorted, no duplicates), as Eigen's SparseMatrix needs it;
    None stays None. The arrays are converted once by the binding either way."""
    if A is None:
        return None
    import scipy.sparse as sp

    A = sp.csc_matrix(A)
    if not A.has_canonical_format:
        A = A.copy()
        A.sum_duplicates()  # also sorts the row indices
    return A


def solve_lyapunov_low_rank(A, B, kind="continuous", *, E=None, check=True, cancel=None,
                            **options):
    """Low-rank ADI for large sparse problems: ``Q = B Bᵀ``, returns ``(Z, summary)`` with
    ``P ≈ Z Zᵀ`` (docs/low-rank-adi.md).

    ``A`` and ``E`` are scipy.sparse matrices (CSC is used as is, other formats and dense
    arrays are converted); ``B`` is dense n x m. Keywords are fields of ``LowRankOptions``
    (``tolerance``, ``max_iterations``, ``shift_strategy`` = ``penzl`` | ``projection``,
    ``shifts``, ..., ``cancel`` = a ``CancellationToken``). The ADI loop polls the token (and
    Ctrl-C) before each step: Ctrl-C raises KeyboardInterrupt within one step; a cancelled token
    ends the solve with status ``cancelled``.
    """
    if cancel is not None:
        options["cancel"] = cancel
    o = _options(_c.LowRankOptions, "solve_lyapunov_low_rank", options)
    Z, s = _c._lyapunov_low_rank(kind, _csc(A), B, _csc(E), o)
    return Z, _check("solve_lyapunov_low_rank", s, check)


def solve_riccati(A, C, Q, R, kind="continuous", method="auto", *, S=None, E=None, check=True,
                  **options):
    """Solves the filter Riccati equation (docs/conventions.md#riccati-equations) for the
    stabilizing P.

    Returns ``(P, summary)``; ``summary.gain`` is the steady-state gain K and
    ``summary.posterior`` the filtered covariance ``P − P Cᵀ (C P Cᵀ + R)⁻¹ C P`` (discrete,
    without S and E; otherwise None). ``method``: ``auto``, ``doubling``, ``newton``,
    ``schur``; keywords are fields of ``RiccatiOptions``.
    """
    o = _options(_c.RiccatiOptions, "solve_riccati", options, method=method)
    P, s, K, post = _c._riccati(kind, A, C, Q, R, S, E, o)
    s.gain = K
    s.posterior = post
    return P, _check("solve_riccati", s, check)


def riccati(kind, A, C, Q, R, **kwargs):
    """``covprop riccati KIND A C Q R``: the same as ``solve_riccati(A, C, Q, R, kind, ...)``."""
    return solve_riccati(A, C, Q, R, kind, **kwargs)


def solve_riccati_low_rank(A, B, C, R, kind="continuous", *, E=None, check=True, **options):
    """Low-rank Riccati (``Q = B Bᵀ``, ``P ≈ Z Zᵀ``) for large sparse A (scipy.sparse).
    Returns ``(Z, summary)``; keywords are fields of ``LowRankRiccatiOptions``."""
    o = _options(_c.LowRankRiccatiOptions, "solve_riccati_low_rank", options)
    Z, s = _c._riccati_low_rank(kind, _csc(A), B, C, R, _csc(E), o)
    return Z, _check("solve_riccati_low_rank", s, check)


def discretize(F, Qc, dt, G=None, *, method="van-loan", check=True, return_summary=False,
               **options):
    """Φ = exp(F Δt) and Q_d = ∫₀^Δt exp(F s) G Q_c Gᵀ exp(Fᵀ s) ds (docs/discretization.md).

    ``G`` None means the identity (Q_c is then n x n). ``method``: ``van-loan``, ``taylor1``,
    ``taylor``, ``structured``, ``auto``; keywords are fields of ``DiscretizationOptions``.
    Returns ``(Phi, Qd)``, or ``(Phi, Qd, summary)`` with ``return_summary=True``.
    """
    o = _options(_c.DiscretizationOptions, "discretize", options, method=method)
    Phi, Qd, s = _c._discretize(F, G, Qc, float(dt), o)
    _check("discretize", s, check)
    return (Phi, Qd, s) if return_summary else (Phi, Qd)


def propagate(Phi, Qd, P0, steps, *, method="auto", block_sizes=(), num_threads=0, cancel=None,
              check=True):
    """Applies ``P ← Φ P Φᵀ + Q_d`` ``steps`` times from P0; returns ``(P, summary)``.

    ``method``: ``auto``, ``dense``, ``block-sparse`` (``summary.method`` may also name the
    ``diagonal-tail`` kernel that auto chose).
    Interruptible: Ctrl-C (or ``cancel.cancel()`` of a CancellationToken) stops it; Ctrl-C
    raises KeyboardInterrupt, a cancelled token gives status ``cancelled``.
    """
    P, s = _c._propagate(Phi, Qd, P0, int(steps), method, list(block_sizes), num_threads, cancel)
    return P, _check("propagate", s, check)


class Predictor:
    """``P ← Φ P Φᵀ + Q_d`` with the library's block-sparse kernel: the structure of Φ and Q_d
    is detected once, each predict() is then cheap (solvers/filter.hpp)."""

    def __init__(self, Phi, Qd, block_sizes=(), num_threads=0):
        self._p = _c.Predictor()
        self._p.prepare(Phi, Qd, list(block_sizes), num_threads)

    @property
    def dim(self):
        """The state dimension n."""
        return self._p.dim

    def predict(self, P, steps=1, check=True):
        """Returns P after ``steps`` predictions (P itself is not modified). A non-finite
        result raises CovpropError (status ``overflow``) unless ``check=False``."""
        out, status = self._p.predict(P, int(steps))
        if check and status != "success":
            raise CovpropError("Predictor.predict", SimpleNamespace(
                status=status, message="the prediction did not succeed"))
        return out


class JosephUpdater:
    """Measurement update in Joseph form, ``P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ`` with
    ``K = P Hᵀ (H P Hᵀ + R)⁻¹`` (solvers/filter.hpp); keeps its workspace between updates."""

    def __init__(self):
        self._u = _c.JosephUpdater()

    def update(self, P, H, R, check=True):
        """Returns ``(P⁺, summary)``; ``H P Hᵀ + R`` not positive definite raises CovpropError
        (status ``not-positive-definite``) unless ``check=False``."""
        out, s = self._u._update(P, H, R)
        return out, _check("JosephUpdater.update", s, check)

    @property
    def gain(self):
        """K of the last update."""
        return self._u.gain

    @property
    def innovation_covariance(self):
        """``S = H P Hᵀ + R`` of the last update."""
        return self._u.innovation_covariance


def joseph_update(P, H, R, check=True):
    """One Joseph-form update: returns ``(P⁺, K, summary)``."""
    u = JosephUpdater()
    out, s = u.update(P, H, R, check=check)
    return out, u.gain, s
