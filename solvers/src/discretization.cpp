#include "covprop/solvers/discretization.hpp"
#include "covprop/core/error.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <utility>

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <unsupported/Eigen/MatrixFunctions>

#include "covprop/core/internal/graph.hpp"
#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/validation.hpp"
#include "covprop/core/linear_model.hpp"

namespace covprop {
namespace {

using Clock = std::chrono::steady_clock;

double RelativeAsymmetry(const Matrix& m) {
  const double nrm = m.norm();
  if (!(nrm > 0)) return 0.0;
  return (m - m.transpose()).norm() / nrm;
}

std::string Number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

using Index = Eigen::Index;
using Method = DiscretizationOptions::Method;

double OneNorm(const Matrix& m) {
  return m.size() ? m.cwiseAbs().colwise().sum().maxCoeff() : 0.0;
}

// Dense Van Loan with scaling and doubling (docs/discretization.md). Returns the squarings.
int DenseVanLoan(const Matrix& F, const Matrix& W, double dt, double max_scaled_norm,
                 Matrix* phi_out, Matrix* qd_out) {
  const Index n = F.rows();
  const double f_norm_dt = OneNorm(F) * dt;
  // Scaled step h = dt / 2^s with ||F||_1 h <= max_scaled_norm keeps exp(-F h) bounded.
  int s = 0;
  if (f_norm_dt > max_scaled_norm)
    s = static_cast<int>(std::ceil(std::log2(f_norm_dt / max_scaled_norm)));
  const double h = std::ldexp(dt, -s);
  Matrix M = Matrix::Zero(2 * n, 2 * n);
  M.topLeftCorner(n, n) = -h * F;
  M.topRightCorner(n, n) = h * W;
  M.bottomRightCorner(n, n) = h * F.transpose();
  const Matrix E = M.exp();
  // E = [[exp(-F h), exp(-F h) Qd(h)], [0, exp(F' h)]] (docs/discretization.md).
  Matrix phi = E.bottomRightCorner(n, n).transpose();
  Matrix qd = phi * E.topRightCorner(n, n);
  // Doubling: Phi(2h) = Phi(h)^2, Qd(2h) = Phi(h) Qd(h) Phi(h)' + Qd(h).
  Matrix tmp(n, n), phi2(n, n);
  for (int k = 0; k < s; ++k) {
    tmp.noalias() = phi * qd;
    qd.noalias() += tmp * phi.transpose();
    phi2.noalias() = phi * phi;
    phi.swap(phi2);
  }
  *phi_out = std::move(phi);
  *qd_out = std::move(qd);
  return s;
}

// Van Loan's pair (Phi, Qd) summed as the power series of the same exponential, for the
// structured method's blocks: Phi(h) = sum (F h)^i / i!, Qd(h) = sum X_i with X_1 = W h,
// X_{i+1} = (F X_i + X_i F') h / (i + 1), at h = dt / 2^s with ||F||_1 h <= 1/4, summed until
// a term is below 1e-18 of the sum (at most 40 terms), then doubled s times as DenseVanLoan
// does. With ||F h|| <= 1/4 the terms fall by 4 (i + 1) each, so rounding stays at a few ulps
// of the sums; F is applied as a sparse matrix (nnz n flops per term instead of n^3), which is
// what makes sensor-error blocks cheap. Requires a symmetric W.
int SeriesVanLoan(const Matrix& F, const Matrix& W, double dt, Matrix* phi_out, Matrix* qd_out) {
  const Index n = F.rows();
  const double f_norm_dt = OneNorm(F) * dt;
  int s = 0;
  if (f_norm_dt > 0.25) s = static_cast<int>(std::ceil(std::log2(f_norm_dt / 0.25)));
  const double h = std::ldexp(dt, -s);
  const Eigen::SparseMatrix<double> Fs = F.sparseView();
  Matrix phi = Matrix::Identity(n, n);
  Matrix term = Matrix::Identity(n, n);
  Matrix x = W * h;
  Matrix qd = x;
  Matrix y(n, n);
  const double w_norm = OneNorm(qd);
  bool phi_done = false, qd_done = w_norm == 0.0;
  for (int i = 1; i <= 40 && !(phi_done && qd_done); ++i) {
    if (!phi_done) {
      y.noalias() = Fs * term;
      term = y * (h / i);
      phi += term;
      phi_done = OneNorm(term) <= 1e-18 * OneNorm(phi);
    }
    if (!qd_done) {
      y.noalias() = Fs * x;  // F X; X symmetric, so X F' = (F X)'
      x = (y + y.transpose()) * (h / (i + 1));
      qd += x;
      qd_done = OneNorm(x) <= 1e-18 * OneNorm(qd);
    }
  }
  Matrix tmp(n, n), phi2(n, n);
  for (int k = 0; k < s; ++k) {
    tmp.noalias() = phi * qd;
    qd.noalias() += tmp * phi.transpose();
    phi2.noalias() = phi * phi;
    phi.swap(phi2);
  }
  *phi_out = std::move(phi);
  *qd_out = std::move(qd);
  return s;
}

// Closed forms of the shaping filters' discrete models (seed Table 4.5), used by the structured
// method for blocks that have one:
//  * a scalar block dx = f x dt + dw (random constant f = w = 0, random walk f = 0, first-order
//    Gauss-Markov f = -beta): Phi = e^{f dt}, Qd = w dt expm1(2 f dt) / (2 f dt), with the
//    ratio 1 at f dt = 0 (expm1 keeps it exact to rounding as f dt -> 0);
//  * a nilpotent block, F^2 = 0 (random ramp, integrated random walk, F = 0): Phi = I + F dt and
//    Qd = W dt + (F W + W F^T) dt^2 / 2 + F W F^T dt^3 / 3 (the series of eq. 4.132 ends there).
// Returns false when neither applies.
bool ClosedForm(const Matrix& F, const Matrix& W, double dt, Matrix* phi, Matrix* qd) {
  const Index n = F.rows();
  if (n == 1) {
    const double x = 2.0 * F(0, 0) * dt;
    const double ratio = x == 0.0 ? 1.0 : std::expm1(x) / x;
    *phi = Matrix::Constant(1, 1, std::exp(F(0, 0) * dt));
    *qd = Matrix::Constant(1, 1, W(0, 0) * dt * ratio);
    return true;
  }
  if (n > 64) return false;  // the F^2 = 0 test costs n^3: only for small blocks
  const Matrix F2 = F * F;
  if (!(F2.array() == 0.0).all()) return false;
  const Matrix X = F * W;
  *phi = Matrix::Identity(n, n) + dt * F;
  *qd = dt * W + (0.5 * dt * dt) * (X + X.transpose()) + (dt * dt * dt / 3.0) * (X * F.transpose());
  return true;
}

// The structured method's kernel for one block: the series for a sparse F (at most 30 % of
// the entries non-zero, or n <= 2) and a symmetric W (always the case for a symmetric Qc),
// else dense Van Loan (Pade), which is the more accurate one for a dense F over a long step.
int BlockVanLoan(const Matrix& F, const Matrix& W, double dt, double max_scaled_norm,
                 bool symmetric, Matrix* phi, Matrix* qd) {
  const Index n = F.rows();
  if (symmetric && ClosedForm(F, W, dt, phi, qd)) return 0;
  const Index nnz = (F.array() != 0.0).count();
  const bool sparse = n <= 2 || static_cast<double>(nnz) <= 0.3 * static_cast<double>(n * n);
  return symmetric && sparse ? SeriesVanLoan(F, W, dt, phi, qd)
                             : DenseVanLoan(F, W, dt, max_scaled_norm, phi, qd);
}

// Taylor series of order N (eq. 4.132), Horner-free accumulation of the terms.
void TaylorSeries(const Matrix& F, const Matrix& W, double dt, int order, Matrix* phi_out,
                  Matrix* qd_out) {
  const Index n = F.rows();
  Matrix phi = Matrix::Identity(n, n);
  Matrix term = Matrix::Identity(n, n);  // (F dt)^i / i!
  Matrix qi = W;                         // Q^(i) dt^i / i!, starting at i = 1
  qi *= dt;
  Matrix qd = qi;
  Matrix next(n, n);
  for (int i = 1; i <= order; ++i) {
    next.noalias() = F * term;
    term = next * (dt / i);
    phi += term;
    if (i < order) {
      // Q^(i+1) dt^(i+1)/(i+1)! = (F X + X F') dt/(i+1) with X = Q^(i) dt^i / i!.
      next.noalias() = F * qi;
      next.noalias() += qi * F.transpose();
      qi = next * (dt / (i + 1));
      qd += qi;
    }
  }
  *phi_out = std::move(phi);
  *qd_out = std::move(qd);
}

// Components (strongly connected, of the graph j -> i for F(i, j) != 0) of the states
// `members`, per member position, in block-triangular order (core/internal/graph.hpp).
std::vector<int> StronglyConnected(const Matrix& F, const std::vector<Index>& members) {
  return internal::StronglyConnectedComponents(internal::NonzeroPattern(F(members, members)))
      .block_of;
}

double Cube(double x) { return x * x * x; }

// One independent group: dense Van Loan, or the block-triangular split when it pays.
// Writes Phi(idx, idx), Qd(idx, idx). Returns the exponentials taken.
int StructuredGroup(const Matrix& F, const Matrix& W, const std::vector<Index>& idx, double dt,
                    double max_scaled_norm, bool symmetric, Matrix* Phi, Matrix* Qd,
                    int* squarings) {
  const Index m = static_cast<Index>(idx.size());
  auto dense = [&]() {
    Matrix phi, qd;
    *squarings = std::max(*squarings, BlockVanLoan(F(idx, idx), W(idx, idx), dt,
                                                   max_scaled_norm, symmetric, &phi, &qd));
    (*Phi)(idx, idx) = phi;
    (*Qd)(idx, idx) = qd;
    return 1;
  };
  if (m < 8) return dense();
  // Split into a hub a and sources c with F[c, a] = 0 (c closed under "is driven by"). Two
  // candidates, the cheaper wins: (A) c = the source SCCs (no edge into them from another
  // SCC); (B) a = the largest SCC and everything it drives, directly or not (for an INS model:
  // the navigation errors), c = the rest (sensor errors, with their own internal chains).
  const std::vector<int> comp = StronglyConnected(F, idx);
  const int ncomp = comp.empty() ? 0 : *std::max_element(comp.begin(), comp.end()) + 1;
  std::vector<char> driven(ncomp, 0);
  std::vector<int> comp_size(ncomp, 0);
  for (Index x = 0; x < m; ++x) ++comp_size[comp[x]];
  for (Index x = 0; x < m; ++x)
    for (Index y = 0; y < m; ++y)
      if (comp[x] != comp[y] && F(idx[x], idx[y]) != 0.0) driven[comp[x]] = 1;  // y drives x
  std::vector<char> in_hub_b(m, 0);
  {
    const int big = static_cast<int>(std::max_element(comp_size.begin(), comp_size.end()) -
                                     comp_size.begin());
    std::vector<Index> queue;
    for (Index x = 0; x < m; ++x)
      if (comp[x] == big) {
        in_hub_b[x] = 1;
        queue.push_back(x);
      }
    while (!queue.empty()) {
      const Index y = queue.back();
      queue.pop_back();
      for (Index x = 0; x < m; ++x)
        if (!in_hub_b[x] && F(idx[x], idx[y]) != 0.0) {
          in_hub_b[x] = 1;
          queue.push_back(x);
        }
    }
  }
  struct Plan {
    std::vector<Index> hub;
    std::vector<std::vector<Index>> bins;
    double cost = std::numeric_limits<double>::infinity();
  };
  auto plan_for = [&](const std::vector<char>& in_hub) {
    Plan plan;
    std::vector<Index> sources;
    for (Index x = 0; x < m; ++x) (in_hub[x] ? plan.hub : sources).push_back(idx[x]);
    if (plan.hub.empty() || sources.empty()) return plan;
    // Source groups: connected through F or W within the sources.
    internal::DisjointSets sets(static_cast<int>(F.rows()));
    std::vector<char> is_source(static_cast<size_t>(F.rows()), 0);
    for (Index i : sources) is_source[static_cast<size_t>(i)] = 1;
    for (Index i : sources)
      for (Index j : sources)
        if (i < j && (W(i, j) != 0.0 || W(j, i) != 0.0 || F(i, j) != 0.0 || F(j, i) != 0.0))
          sets.Unite(static_cast<int>(i), static_cast<int>(j));
    // Bin the groups: a bin of g source states costs (|a| + g)^3, so bins of about |a|/2
    // states minimize sum (|a| + g)^3 over the bins for a fixed total.
    const double a = static_cast<double>(plan.hub.size());
    const Index target = std::max<Index>(1, static_cast<Index>(plan.hub.size() / 2));
    // The groups in the order of their smallest state (only sources are ever united, so a
    // set is all sources or a single other state).
    for (const std::vector<int>& g : sets.Sets()) {
      if (!is_source[static_cast<size_t>(g.front())]) continue;
      if (plan.bins.empty() || static_cast<Index>(plan.bins.back().size()) >= target)
        plan.bins.emplace_back();
      plan.bins.back().insert(plan.bins.back().end(), g.begin(), g.end());
    }
    plan.cost = Cube(a);
    for (const auto& b : plan.bins) plan.cost += Cube(a + static_cast<double>(b.size()));
    return plan;
  };
  std::vector<char> in_hub_a(m, 0);
  for (Index x = 0; x < m; ++x) in_hub_a[x] = driven[comp[x]];
  Plan plan = plan_for(in_hub_a);
  Plan plan_b = plan_for(in_hub_b);
  if (plan_b.cost < plan.cost) plan = std::move(plan_b);
  if (!(plan.cost <= 0.5 * Cube(static_cast<double>(m)))) return dense();
  const std::vector<Index>& hub = plan.hub;
  const std::vector<std::vector<Index>>& bins = plan.bins;

  int exps = 0;
  // The hub alone: Phi_aa and the Qd of the noise entering the hub directly (W_aa).
  {
    Matrix phi, qd;
    *squarings = std::max(*squarings, BlockVanLoan(F(hub, hub), W(hub, hub), dt,
                                                   max_scaled_norm, symmetric, &phi, &qd));
    (*Phi)(hub, hub) = phi;
    (*Qd)(hub, hub) = qd;
    ++exps;
  }
  // Each bin c_j: the subsystem a + c_j with W restricted to the entries that involve c_j.
  // By linearity of Qd in W, the parts add up; Phi(a, c_j), Phi(c_j, c_j), Qd(a, c_j),
  // Qd(c_j, c_j) come from this subsystem alone (docs/discretization.md).
  const Index na = static_cast<Index>(hub.size());
  for (const auto& bin : bins) {
    std::vector<Index> sub = hub;
    sub.insert(sub.end(), bin.begin(), bin.end());
    Matrix w = W(sub, sub);
    w.topLeftCorner(na, na).setZero();
    Matrix phi, qd;
    *squarings = std::max(*squarings, BlockVanLoan(F(sub, sub), w, dt, max_scaled_norm,
                                                   symmetric, &phi, &qd));
    ++exps;
    const Index nc = static_cast<Index>(bin.size());
    (*Phi)(hub, bin) = phi.topRightCorner(na, nc);
    (*Phi)(bin, bin) = phi.bottomRightCorner(nc, nc);
    Matrix qaa = (*Qd)(hub, hub);
    qaa += qd.topLeftCorner(na, na);
    (*Qd)(hub, hub) = qaa;
    (*Qd)(hub, bin) = qd.topRightCorner(na, nc);
    (*Qd)(bin, hub) = qd.bottomLeftCorner(nc, na);
    (*Qd)(bin, bin) = qd.bottomRightCorner(nc, nc);
  }
  return exps;
}

void CheckStep(double dt) {
  if (!std::isfinite(dt) || !(dt > 0))
    throw InputError("dt must be a finite number > 0, got " + Number(dt));
}

}  // namespace

std::vector<std::vector<Index>> IndependentStateGroups(const Matrix& F, const Matrix& W) {
  if (F.rows() != F.cols() || W.rows() != F.rows() || W.cols() != F.cols())
    throw InputError("IndependentStateGroups: F and W must be n x n");
  const int n = static_cast<int>(F.rows());
  internal::DisjointSets sets(n);  // core/internal/graph.hpp
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      if (i != j && (F(i, j) != 0.0 || W(i, j) != 0.0)) sets.Unite(i, j);
  std::vector<std::vector<Index>> groups;
  for (const std::vector<int>& set : sets.Sets()) groups.emplace_back(set.begin(), set.end());
  return groups;
}

bool DiscretizationOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  switch (method) {
    case Method::kVanLoan:
    case Method::kTaylor1:
    case Method::kTaylor:
    case Method::kStructured:
    case Method::kAuto:
      break;
    default:
      return fail("unknown discretization method");
  }
  if (!std::isfinite(max_scaled_norm) || !(max_scaled_norm > 0))
    return fail("max_scaled_norm must be finite and > 0");
  if (!(taylor_warning_threshold >= 0))
    return fail("taylor_warning_threshold must be >= 0");
  if (taylor_order < 1 || taylor_order > 30)
    return fail("taylor_order must be in 1..30, got " + std::to_string(taylor_order));
  if (!(taylor_error_tolerance >= 0)) return fail("taylor_error_tolerance must be >= 0");
  return true;
}

const char* ToString(DiscretizationOptions::Method method) {
  switch (method) {
    case Method::kVanLoan:
      return "van-loan";
    case Method::kTaylor1:
      return "taylor1";
    case Method::kTaylor:
      return "taylor";
    case Method::kStructured:
      return "structured";
    case Method::kAuto:
      return "auto";
  }
  return "unknown";
}

bool FromString(const std::string& text, DiscretizationOptions::Method* method) {
  for (Method m : {Method::kAuto, Method::kVanLoan, Method::kStructured, Method::kTaylor,
                   Method::kTaylor1})
    if (text == ToString(m)) {
      *method = m;
      return true;
    }
  return false;
}

std::string DiscretizationSummary::MethodName() const {
  return method == Method::kTaylor ? "taylor" + std::to_string(taylor_order) : ToString(method);
}

std::vector<std::string> DiscretizationMethodNames() {
  return {"auto", "van-loan", "structured", "taylor", "taylor1"};
}

DiscretizationSummary Discretize(const Matrix& F, const Matrix& G, const Matrix& Qc, double dt,
                                const DiscretizationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("DiscretizationOptions: " + why);
  if (F.rows() != F.cols()) throw InputError("F must be square, but it is " + SizeText(F));
  if (F.rows() == 0) throw InputError("F is empty (0 x 0)");
  const Eigen::Index n = F.rows();
  if (G.rows() != n)
    throw InputError("G is " + SizeText(G) + " but F is " + SizeText(F) + "; G needs " +
                                std::to_string(n) + " rows");
  if (Qc.rows() != G.cols() || Qc.cols() != G.cols())
    throw InputError("Qc is " + SizeText(Qc) + " but G is " + SizeText(G) + "; Qc must be " +
                                std::to_string(G.cols()) + " x " + std::to_string(G.cols()));
  CheckStep(dt);
  RequireFinite(F, "F");
  RequireFinite(G, "G");
  RequireFinite(Qc, "Qc");
  const double f_norm_dt = OneNorm(F) * dt;  // ||F||_1 dt
  if (!std::isfinite(f_norm_dt))
    throw InputError("||F|| dt overflows (" + Number(dt) + " s step)");

  const auto start = Clock::now();
  DiscretizationSummary result;

  // W = G Qc G^T; a symmetric Qc gives an exactly symmetric W (a BLAS product need not be).
  const bool symmetric = IsExactlySymmetric(Qc);
  Matrix W = G * Qc * G.transpose();
  if (symmetric) {
    Symmetrize(&W);
  } else {
    result.warnings.push_back("Qc is not symmetric: Qd is computed from G Qc G' as given and is "
                              "not symmetric");
  }

  Method method = options.method;
  std::vector<std::vector<Index>> groups;
  if (method == Method::kStructured || method == Method::kAuto)
    groups = IndependentStateGroups(F, W);
  if (method == Method::kAuto) method = (n >= 16) ? Method::kStructured : Method::kVanLoan;

  const bool taylor = method == Method::kTaylor1 || method == Method::kTaylor;
  if (taylor) {
    const int order = method == Method::kTaylor1 ? 1 : options.taylor_order;
    if (order == 1) {
      result.Phi = Matrix::Identity(n, n) + dt * F;
      result.Qd = dt * W;
    } else {
      TaylorSeries(F, W, dt, order, &result.Phi, &result.Qd);
    }
    result.method = order == 1 ? Method::kTaylor1 : Method::kTaylor;
    result.taylor_order = order;
    if (f_norm_dt > options.taylor_warning_threshold && order == 1)
      result.warnings.push_back("taylor1 is first order: ||F||_1 dt = " + Number(f_norm_dt) +
                                " > " + Number(options.taylor_warning_threshold) +
                                ", so Phi and Qd may be poor (use van-loan)");
  } else if (method == Method::kStructured) {
    result.method = Method::kStructured;
    result.Phi = Matrix::Zero(n, n);
    result.Qd = Matrix::Zero(n, n);
    int squarings = 0, exps = 0;
    for (const auto& g : groups)
      exps += StructuredGroup(F, W, g, dt, options.max_scaled_norm, symmetric, &result.Phi,
                              &result.Qd, &squarings);
    result.squarings = squarings;
    result.blocks = static_cast<int>(groups.size());
    result.exponentials = exps;
  } else {
    result.method = Method::kVanLoan;
    result.squarings = DenseVanLoan(F, W, dt, options.max_scaled_norm, &result.Phi, &result.Qd);
    result.blocks = 1;
    result.exponentials = 1;
  }

  if (!result.Phi.allFinite() || !result.Qd.allFinite()) {
    result.status = Status::kOverflow;
    result.message = "Phi or Qd has non-finite entries (||F||_1 dt = " + Number(f_norm_dt) +
                     "; an unstable F over a long step overflows)";
  } else {
    result.symmetry_defect = RelativeAsymmetry(result.Qd);
    if (symmetric) Symmetrize(&result.Qd);
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();

  // A-posteriori error of a Taylor result: the distance to Van Loan (outside the timing).
  if (taylor && options.estimate_error && result.status == Status::kSuccess) {
    Matrix phi_ref, qd_ref;
    DenseVanLoan(F, W, dt, options.max_scaled_norm, &phi_ref, &qd_ref);
    if (phi_ref.allFinite() && qd_ref.allFinite()) {
      const double qn = qd_ref.norm();
      result.phi_error = (result.Phi - phi_ref).norm() / phi_ref.norm();
      result.qd_error = (result.Qd - qd_ref).norm() / (qn > 0 ? qn : 1.0);
      const double worst = std::max(result.phi_error, result.qd_error);
      if (worst > options.taylor_error_tolerance)
        result.warnings.push_back(result.MethodName() + " is poor at this step: relative error " +
                                  Number(result.phi_error) + " in Phi, " +
                                  Number(result.qd_error) + " in Qd against van-loan (> " +
                                  Number(options.taylor_error_tolerance) + ")");
    }
  }
  return result;
}

DiscretizationSummary Discretize(const Matrix& F, const Matrix& Qc, double dt,
                                const DiscretizationOptions& options) {
  if (F.rows() != F.cols()) throw InputError("F must be square, but it is " + SizeText(F));
  if (Qc.rows() != F.rows() || Qc.cols() != F.cols())
    throw InputError("Qc is " + SizeText(Qc) + " but F is " + SizeText(F) +
                                " (without G, Qc must be n x n)");
  return Discretize(F, Matrix::Identity(F.rows(), F.rows()), Qc, dt, options);
}

DiscretizationSummary Discretize(const LinearModel& model, double dt,
                                const DiscretizationOptions& options) {
  return Discretize(model.F, model.G, model.Qc, dt, options);
}

Matrix DiscretizeMeasurementNoise(const Matrix& R, double dt, MeasurementSampling sampling) {
  if (R.rows() != R.cols()) throw InputError("R must be square, but it is " + SizeText(R));
  RequireFinite(R, "R");
  CheckStep(dt);
  return sampling == MeasurementSampling::kAverage ? Matrix(R / dt) : Matrix(R * dt);
}

Matrix DiscretizeMeasurementNoise(const std::function<Matrix(double)>& R, double t0, double t1,
                                  MeasurementSampling sampling, int panels) {
  if (!R) throw InputError("R(t) is empty");
  if (!std::isfinite(t0) || !std::isfinite(t1) || !(t1 > t0))
    throw InputError("need finite t0 < t1, got " + Number(t0) + ", " + Number(t1));
  if (panels < 1) throw InputError("panels must be >= 1");
  // 3-point Gauss-Legendre on [-1, 1]: nodes 0, +-sqrt(3/5); weights 8/9, 5/9.
  const double node = std::sqrt(0.6);
  const double width = (t1 - t0) / panels;
  Matrix sum;
  for (int p = 0; p < panels; ++p) {
    const double mid = t0 + (p + 0.5) * width;
    for (const auto& [x, w] : {std::pair{-node, 5.0 / 9}, std::pair{0.0, 8.0 / 9},
                               std::pair{node, 5.0 / 9}}) {
      const Matrix r = R(mid + 0.5 * width * x);
      if (sum.size() == 0) {
        if (r.rows() != r.cols() || r.size() == 0)
          throw InputError("R(t) must be square and non-empty, got " + SizeText(r));
        sum = Matrix::Zero(r.rows(), r.cols());
      }
      if (r.rows() != sum.rows() || r.cols() != sum.cols())
        throw InputError("R(t) changes size over the interval");
      RequireFinite(r, "R(t)");
      sum += (0.5 * width * w) * r;
    }
  }
  const double dt = t1 - t0;
  return DiscretizeMeasurementNoise(Matrix(sum / dt), dt, sampling);  // R-bar, eq. 4.138
}

DiscreteMeasurement DiscretizeMeasurement(const LinearModel& model, double dt,
                                          MeasurementSampling sampling) {
  DiscreteMeasurement out;
  out.H = model.H;
  out.R = model.R.size() ? DiscretizeMeasurementNoise(model.R, dt, sampling)
                         : Matrix(model.R.rows(), model.R.cols());
  if (model.R.size() == 0) CheckStep(dt);
  return out;
}

}  // namespace covprop
