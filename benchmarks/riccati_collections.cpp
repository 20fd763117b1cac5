/// \file
/// covprop-riccati-collections: every example of SLICOT's CAREX (BB01AD) and DAREX (BB02AD)
/// collections, parameter sweeps included, solved by covprop (`SolveRiccati`, method auto) and
/// by SLICOT SB02OD; benchmarks/scipy_riccati.py adds SciPy and writes the table of
/// docs/riccati.md#carex-and-darex (scripts/bench --collections runs both).
///
///   covprop-riccati-collections OUT_DIR [--data DIR]
///
/// For each case OUT_DIR/<id>/ receives the regulator data of the generator (A, B, Q, R, S when
/// nonzero, X when the exact solution is known) and the two solutions (X_covprop, X_sb02od) as
/// Matrix Market files, and OUT_DIR/cases.tsv one line per case (what each solver reported).
/// The collections state the regulator equations
///   continuous  0 = Q + A^T X + X A - X B R^-1 B^T X,
///   discrete    X = A^T X A - (A^T X B + S)(R + B^T X B)^-1 (B^T X A + S^T) + Q,
/// whose duals are covprop's filter equations (docs/conventions.md#riccati-equations) with
/// A -> A^T, C = B^T, S unchanged; P = X. Examples that read a data file of the collection
/// (CAREX 1.3-1.6, 2.9, 4.4; DAREX 1.5-1.8, 1.10, 1.11, 1.13) are generated when the file
/// (BB01103.dat, ...) is in --data DIR, and listed as "no data file" otherwise.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/core/status.hpp"
#include "covprop/solvers/riccati.hpp"
#include "slicot.hpp"

extern "C" {
void bb01ad_(const char* def, const int* nr, double* dpar, int* ipar, const int* bpar,
             char* chpar, int* vec, int* n, int* m, int* p, double* a, const int* lda, double* b,
             const int* ldb, double* c, const int* ldc, double* g, const int* ldg, double* q,
             const int* ldq, double* x, const int* ldx, double* dwork, const int* ldwork,
             int* info, std::size_t, std::size_t);
void bb02ad_(const char* def, const int* nr, double* dpar, int* ipar, const int* bpar,
             char* chpar, int* vec, int* n, int* m, int* p, double* a, const int* lda, double* b,
             const int* ldb, double* c, const int* ldc, double* q, const int* ldq, double* r,
             const int* ldr, double* s, const int* lds, double* x, const int* ldx,
             double* dwork, const int* ldwork, int* info, std::size_t, std::size_t);
}

namespace {

using covprop::Matrix;
namespace fs = std::filesystem;

constexpr int kMax = 448;  // leading dimension of every generator array (largest n: 421)

/// One example with its parameters: `dpar` / `ipar` as BB01AD / BB02AD take them (DEF = 'N').
struct Case {
  bool continuous = true;
  int group = 1, number = 1;
  std::vector<double> dpar;  // empty: the generator's defaults (DEF = 'D')
  int size = 0;              // IPAR(1); 0: default
  std::string parameter;     // what the sweep varies, for the table
};

/// Regulator data of one generated example.
struct Example {
  int info = 0;
  std::string note;
  Matrix A, B, Q, R, S, X;  // S, X empty when absent
};

Matrix Block(const std::vector<double>& v, int rows, int cols) {
  Matrix M(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) M(i, j) = v[static_cast<std::size_t>(j) * kMax + i];
  return M;
}

Matrix Symmetric(const Matrix& M) { return 0.5 * (M + M.transpose()); }

std::string Trim(const char* text, std::size_t len) {
  std::string s(text, len);
  s.erase(s.find_last_not_of(' ') + 1);
  for (char& ch : s)
    if (ch == '\t' || ch == '\n') ch = ' ';
  return s;
}

Example Generate(const Case& c) {
  Example e;
  const int ld = kMax, ldwork = kMax * kMax;
  std::vector<double> a(kMax * kMax), b(kMax * kMax), cm(kMax * kMax), q(kMax * kMax),
      r(kMax * kMax), s(kMax * kMax), x(kMax * kMax), dwork(ldwork);
  std::vector<double> dpar(7, 0.0);
  std::copy(c.dpar.begin(), c.dpar.end(), dpar.begin());
  int ipar[4] = {c.size, 0, 0, 0}, vec[10] = {}, n = 0, m = 0, p = 0;
  const int nr[2] = {c.group, c.number};
  const char def = c.dpar.empty() && c.size == 0 ? 'D' : 'N';
  char chpar[256];
  std::fill(std::begin(chpar), std::end(chpar), ' ');
  if (c.continuous) {
    // BPAR: B and R (not G), R full; Q formed (not C, W), full.
    const int bpar[6] = {0, 1, 1, 1, 1, 1};
    bb01ad_(&def, nr, dpar.data(), ipar, bpar, chpar, vec, &n, &m, &p, a.data(), &ld, b.data(),
            &ld, cm.data(), &ld, r.data(), &ld, q.data(), &ld, x.data(), &ld, dwork.data(),
            &ldwork, &e.info, 1, 255);
  } else {
    // BPAR: Q formed, full; B and R (not G), full; S returned.
    const int bpar[7] = {1, 1, 1, 0, 1, 1, 1};
    bb02ad_(&def, nr, dpar.data(), ipar, bpar, chpar, vec, &n, &m, &p, a.data(), &ld, b.data(),
            &ld, cm.data(), &ld, q.data(), &ld, r.data(), &ld, s.data(), &ld, x.data(), &ld,
            dwork.data(), &ldwork, &e.info, 1, 255);
  }
  e.note = Trim(chpar, 255);
  if (e.info != 0) return e;
  e.A = Block(a, n, n);
  e.B = Block(b, n, m);
  e.Q = Symmetric(Block(q, n, n));
  e.R = Symmetric(Block(r, m, m));
  if (!c.continuous) {
    Matrix S = Block(s, n, m);
    if (S.norm() > 0.0) e.S = S;
  }
  if (vec[c.continuous ? 8 : 9]) e.X = Block(x, n, n);
  return e;
}

/// SB02OD on the regulator data; X empty when it fails.
Matrix Sb02od(bool continuous, const Example& e, int* info, double* rcond) {
  const int n = static_cast<int>(e.A.rows()), m = static_cast<int>(e.B.cols()), p = 0;
  const int nn = 2 * n, nnm = nn + m, ldl = std::max(1, n);
  Matrix X(n, n), S(nnm, nnm), T(nnm, nn), U(nn, nn);
  Matrix L = e.S.size() ? e.S : Matrix::Zero(n, m);
  std::vector<double> alfar(nn), alfai(nn), beta(nn);
  std::vector<int> iwork(std::max({1, m, nn})), bwork(nn);
  const int ldwork = std::max({7 * (nn + 1) + 16, 16 * n, nnm, 3 * m}) + 64 * nnm;
  std::vector<double> dwork(ldwork);
  double tol = 0.0;
  const char dico = continuous ? 'C' : 'D', jobl = e.S.size() ? 'N' : 'Z';
  sb02od_(&dico, "B", "N", "U", &jobl, "S", &n, &m, &p, e.A.data(), &n, e.B.data(), &n,
          e.Q.data(), &n, e.R.data(), &m, L.data(), &ldl, rcond, X.data(), &n, alfar.data(),
          alfai.data(), beta.data(), S.data(), &nnm, T.data(), &nnm, U.data(), &nn, &tol,
          iwork.data(), dwork.data(), &ldwork, bwork.data(), info, 1, 1, 1, 1, 1, 1);
  if (*info != 0) return Matrix();
  return Symmetric(X);
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

std::vector<Case> AllCases() {
  std::vector<Case> cases;
  auto add = [&](bool cont, int g, int k, std::vector<double> dpar = {}, int size = 0,
                 std::string what = "") {
    cases.push_back({cont, g, k, std::move(dpar), size, std::move(what)});
  };
  auto decades = [](int from, int to) {
    std::vector<double> v;
    for (int e = from; from <= to ? e <= to : e >= to; e += from <= to ? 1 : -1)
      v.push_back(std::pow(10.0, e));
    return v;
  };
  // CAREX. Group 1: fixed; 1.3-1.6 read data files.
  for (int k = 1; k <= 6; ++k) add(true, 1, k);
  // Group 2: the parameter from 1 towards the ill-conditioned end (documented default inside).
  for (double eps : decades(0, -8)) add(true, 2, 1, {eps}, 0, "eps=" + Num(eps));
  for (double eps : decades(0, -8)) add(true, 2, 2, {eps}, 0, "eps=" + Num(eps));
  for (double eps : decades(0, 8)) add(true, 2, 3, {eps}, 0, "eps=" + Num(eps));
  for (double eps : decades(0, -8)) add(true, 2, 4, {eps}, 0, "eps=" + Num(eps));
  for (double eps : {1.0, 1e-2, 1e-4, 1e-6, 1e-8, 0.0})
    add(true, 2, 5, {eps}, 0, "eps=" + Num(eps));
  for (double eps : decades(0, 8)) add(true, 2, 6, {eps}, 0, "eps=" + Num(eps));
  for (double eps : decades(0, -8)) add(true, 2, 7, {eps}, 0, "eps=" + Num(eps));
  for (double eps : decades(0, -8)) add(true, 2, 8, {eps}, 0, "eps=" + Num(eps));
  add(true, 2, 9, {1.0}, 1, "LQR");
  add(true, 2, 9, {1.0}, 2, "Kalman filter");
  // Group 3: scalable, parameter-free.
  for (int l : {5, 10, 20, 50}) add(true, 3, 1, {0.0}, l, "l=" + std::to_string(l));
  for (int n : {8, 16, 64, 128}) add(true, 3, 2, {0.0}, n, "n=" + std::to_string(n));
  // Group 4: scalable with parameters (defaults of BB01AD besides the size).
  for (int n : {5, 10, 21, 30}) add(true, 4, 1, {1.0, 1.0}, n, "n=" + std::to_string(n));
  for (double q : {1e-4, 1e4}) add(true, 4, 1, {q, 1.0}, 21, "n=21 q=" + Num(q));
  for (int n : {20, 100, 200})
    add(true, 4, 2, {0.01, 1.0, 1.0, 0.2, 0.3, 0.2, 0.3}, n, "n=" + std::to_string(n));
  for (int l : {10, 30, 60}) add(true, 4, 3, {4.0, 4.0, 1.0}, l, "l=" + std::to_string(l));
  add(true, 4, 4);
  // DAREX. Group 1: fixed; 1.5-1.8, 1.10, 1.11, 1.13 read data files.
  for (int k = 1; k <= 13; ++k) add(false, 1, k);
  for (double r : decades(-4, 8)) add(false, 2, 1, {r}, 0, "r=" + Num(r));
  for (double eps : decades(0, 8)) add(false, 2, 2, {eps}, 0, "eps=" + Num(eps));
  for (double eps : decades(0, 8)) add(false, 2, 3, {eps}, 0, "eps=" + Num(eps));
  for (double eps : decades(0, 8)) add(false, 2, 4, {eps}, 0, "eps=" + Num(eps));
  for (double tau : {1.0, 1e2, 1e4, 1e6, 1e8})
    add(false, 2, 5, {tau, 1.0, 1.0, 0.25}, 4, "tau=" + Num(tau));
  for (int n : {10, 50, 100, 200}) add(false, 4, 1, {1.0}, n, "n=" + std::to_string(n));
  for (double r : {1e-6, 1e6}) add(false, 4, 1, {r}, 100, "n=100 r=" + Num(r));
  return cases;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: covprop-riccati-collections OUT_DIR [--data DIR]\n";
    return 2;
  }
  const fs::path out = fs::absolute(argv[1]);
  fs::path data = fs::current_path();
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "--data" && i + 1 < argc) data = fs::absolute(argv[++i]);
  fs::create_directories(out);
  std::ofstream tsv(out / "cases.tsv");
  tsv << "id\tkind\texample\tparameter\tn\tm\tgenerator\tcovprop_status\tcovprop_method\t"
         "covprop_message\trcond_estimate\tforward_error_bound\tsb02od_info\tsb02od_rcond\n";
  int count = 0;
  for (const Case& c : AllCases()) {
    const std::string example = (c.continuous ? "CAREX " : "DAREX ") + std::to_string(c.group) +
                                "." + std::to_string(c.number);
    const std::string id = (c.continuous ? "carex_" : "darex_") + std::to_string(c.group) +
                           "_" + std::to_string(c.number) + "_" + std::to_string(count++);
    // The generators open their data files relative to the working directory.
    const fs::path here = fs::current_path();
    fs::current_path(data);
    const Example e = Generate(c);
    fs::current_path(here);
    tsv << id << '\t' << (c.continuous ? "continuous" : "discrete") << '\t' << example << '\t'
        << (c.parameter.empty() ? "default" : c.parameter) << '\t';
    if (e.info != 0) {
      tsv << "\t\t" << (e.info == 1 ? "no data file" : "generator info " + std::to_string(e.info))
          << "\t\t\t\t\t\t\t\n";
      continue;
    }
    const fs::path dir = out / id;
    fs::create_directories(dir);
    auto write = [&](const char* name, const Matrix& M) {
      if (M.size()) covprop::WriteMatrixMarket((dir / name).string(), M);
    };
    write("A.mtx", e.A);
    write("B.mtx", e.B);
    write("Q.mtx", e.Q);
    write("R.mtx", e.R);
    write("S.mtx", e.S);
    write("X.mtx", e.X);
    const auto kind =
        c.continuous ? covprop::EquationKind::kContinuous : covprop::EquationKind::kDiscrete;
    const Matrix F = e.A.transpose(), C = e.B.transpose();
    Matrix P;
    std::string status, method, message, rcond = "nan", bound = "nan";
    try {
      covprop::RiccatiOptions options;
      options.estimate_condition = 1;
      const covprop::RiccatiSummary s = covprop::SolveRiccati(
          kind, F, C, e.Q, e.R, &P, options, e.S.size() ? &e.S : nullptr);
      status = covprop::ToString(s.status);
      method = covprop::ToString(s.method);
      message = s.message;
      rcond = Num(s.rcond_estimate);
      bound = Num(s.forward_error_bound);
      write("X_covprop.mtx", P);  // also a refused P, to show what was refused
    } catch (const covprop::InputError& err) {
      status = "InputError";
      message = err.what();
    }
    for (char& ch : message)
      if (ch == '\t' || ch == '\n') ch = ' ';
    int info = 0;
    double sb_rcond = 0.0;
    const Matrix X = Sb02od(c.continuous, e, &info, &sb_rcond);
    write("X_sb02od.mtx", X);
    tsv << e.A.rows() << '\t' << e.B.cols() << '\t' << "ok" << '\t' << status << '\t' << method
        << '\t' << message << '\t' << rcond << '\t' << bound << '\t' << info << '\t'
        << Num(sb_rcond) << '\n';
  }
  std::cout << "covprop-riccati-collections: " << count << " cases in " << out.string() << "\n";
  return 0;
}
