// Hostile input for every `covprop` command: malformed, truncated, binary and empty files,
// impossible sizes, non-finite numbers, dimension clashes and bad option values. Each must give
// exit status 2 with exactly one stderr line naming the problem, write no result file (and leave
// an existing one untouched), never crash, never hang (every run has a deadline) and never make
// a huge allocation (runs are under an address-space limit, like `ulimit -v`, except in
// sanitizer builds whose shadow memory needs terabytes of address space). SIGINT on a long run
// stops it with status 130 and no result file. docs/reliability.md describes the policy.

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "cli_test_support.hpp"
#include "covprop/core/types.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define COVPROP_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define COVPROP_TEST_ASAN 1
#endif
#endif

namespace covprop {
namespace {

namespace fs = std::filesystem;
using test::Contains;
using test::LineCount;
using test::ReadText;

#ifdef COVPROP_TEST_ASAN
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// Address-space limit of every run (RLIMIT_AS, what `ulimit -v` sets): far above what these
// small inputs need, far below what an allocation sized from a hostile header would take.
constexpr rlim_t kAddressSpaceLimit = rlim_t{1} << 30;  // 1 GiB
// No single run of these small inputs may take longer (a hang is a failure, not a wait).
constexpr double kRunDeadlineSeconds = kSanitized ? 60.0 : 20.0;

struct GuardedResult {
  int code = -1;           // exit status when it exited
  int signal = 0;          // the signal that killed it, 0 when it exited
  bool timed_out = false;  // killed by the deadline
  int interrupts_sent = 0;
  std::string out;
  std::string err;
};

// In the child before exec: one BLAS thread, and an address-space limit (not under ASan).
void LimitChild() {
  ::setenv("OPENBLAS_NUM_THREADS", "1", 1);
  if (!kSanitized) {
    struct rlimit limit {kAddressSpaceLimit, kAddressSpaceLimit};
    ::setrlimit(RLIMIT_AS, &limit);
  }
}

// Runs covprop with `args` in `dir`: stdin /dev/null, stdout/stderr captured, one BLAS thread,
// an address-space limit (not under ASan), killed at the deadline. With `interrupts` > 0 it gets
// that many SIGINTs, without any sleep deciding when: the first once covprop has installed its
// handler and `ready` (if given) says the run is where the test wants it, each further one
// once the previous was delivered (test::ReadyForSigint).
GuardedResult RunGuarded(const fs::path& dir, const std::vector<std::string>& args,
                         int interrupts = 0, const std::function<bool()>& ready = {}) {
  GuardedResult r;
#ifdef COVPROP_CLI_PATH
  const std::string out_path = (dir / "guarded_stdout.txt").string();
  const std::string err_path = (dir / "guarded_stderr.txt").string();
  const pid_t pid = covprop::test::SpawnCovprop(args, out_path, err_path, &LimitChild);
  if (pid <= 0) return r;
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  int status = 0;
  bool ready_seen = !ready;
  while (true) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (r.interrupts_sent < interrupts && (ready_seen || (ready_seen = ready())) &&
        test::ReadyForSigint(pid, r.interrupts_sent)) {
      ::kill(pid, SIGINT);
      ++r.interrupts_sent;
    }
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    if (elapsed > kRunDeadlineSeconds) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  r.out = ReadText(out_path);
  r.err = ReadText(err_path);
  fs::remove(out_path);
  fs::remove(err_path);
#else
  (void)dir;
  (void)args;
  (void)interrupts;
  (void)ready;
#endif
  return r;
}

std::string Describe(const std::vector<std::string>& args) {
  std::string s = "covprop";
  for (const std::string& a : args) s += " '" + a + "'";
  return s;
}

// The hostile matrix files: (file name, contents). Every one must be refused wherever a matrix
// file is read. Sizes are tiny; the "huge" ones only claim to be huge.
std::vector<std::pair<std::string, std::string>> HostileMatrixFiles() {
  const std::string banner = "%%MatrixMarket matrix array real general\n";
  const std::string coord = "%%MatrixMarket matrix coordinate real general\n";
  std::string binary;
  for (int i = 0; i < 512; ++i) binary.push_back(static_cast<char>((i * 37 + 11) % 256));
  std::string nul_in_number = banner + "1 1\n1";
  nul_in_number.push_back('\0');
  nul_in_number += "5\n";
  return {
      {"empty.mtx", ""},
      {"blank.mtx", "\n\n   \n"},
      {"binary.mtx", binary},
      {"banner_only.mtx", banner},
      {"no_banner.mtx", "2 2\n1\n0\n0\n1\n"},
      {"truncated.mtx", banner + "2 2\n1\n0\n"},
      {"too_many.mtx", banner + "1 1\n1\n2\n"},
      {"nul_byte.mtx", nul_in_number},
      {"huge_array.mtx", banner + "4000000000 4000000000\n1\n"},
      {"huge_coord.mtx", coord + "3000000000 3000000000 1\n1 1 1\n"},
      {"huge_nnz.mtx", coord + "2 2 999999999999999999\n1 1 1\n"},
      {"overflow_size.mtx", coord + "99999999999999999999999 2 1\n1 1 1\n"},
      {"negative_size.mtx", banner + "-2 2\n1\n2\n"},
      {"nan.mtx", banner + "1 1\nnan\n"},
      {"inf.mtx", banner + "1 1\n-Infinity\n"},
      {"overflow_value.mtx", banner + "1 1\n1e999\n"},
      {"bad_number.mtx", banner + "1 1\n1.2.3\n"},
      {"index_range.mtx", coord + "1 1 1\n2 1 1\n"},
      {"complex.mtx", "%%MatrixMarket matrix coordinate complex general\n1 1 1\n1 1 1 0\n"},
  };
}

// A failed run that followed the rules: exit 2, one "covprop: " line that names `must_name`.
void ExpectRefused(const GuardedResult& r, const std::vector<std::string>& args,
                   const std::string& must_name) {
  const std::string what = Describe(args);
  EXPECT_FALSE(r.timed_out) << what << ": hung (killed after the deadline)";
  EXPECT_EQ(r.signal, 0) << what << ": killed by signal " << r.signal << "\n" << r.err;
  EXPECT_EQ(r.code, 2) << what << "\nstderr: " << r.err;
  EXPECT_EQ(LineCount(r.err), 1) << what << "\nstderr: " << r.err;
  EXPECT_EQ(r.err.rfind("covprop: ", 0), 0u) << what << "\nstderr: " << r.err;
  if (!must_name.empty())
    EXPECT_TRUE(Contains(r.err, must_name)) << what << ": does not name '" << must_name
                                            << "'\nstderr: " << r.err;
}

class CliHostileTest : public test::CliFixture {
 protected:
  void SetUp() override {
    test::CliFixture::SetUp();
    if (IsSkipped()) return;
    const Matrix a = (Matrix(2, 2) << -1.0, 0.5, 0.0, -2.0).finished();
    const Matrix q = (Matrix(2, 2) << 1.0, 0.2, 0.2, 2.0).finished();
    const Matrix phi = (Matrix(2, 2) << 0.9, 0.1, 0.0, 0.8).finished();
    good_a_ = Write("A.mtx", a);
    good_q_ = Write("Q.mtx", q);
    good_b_ = Write("B.mtx", Matrix::Identity(2, 1));
    good_e_ = Write("E.mtx", Matrix::Identity(2, 2));
    good_phi_ = Write("Phi.mtx", phi);
    good_p_ = Write("P.mtx", q);
    big_ = Write("Big.mtx", Matrix::Identity(3, 3));
    rect_ = Write("Rect.mtx", Matrix::Ones(2, 3));
  }

  // Output paths every command might write; none may exist after a refused run, except the
  // sentinel, which must keep its contents.
  std::vector<std::string> OutputPaths() const {
    return {PathOf("out.mtx"), PathOf("phi_out.mtx"), PathOf("qd_out.mtx"),
            PathOf("factor_out.mtx"), PathOf("out.csv"), PathOf("out.png")};
  }
  void ExpectNoOutputs(const std::vector<std::string>& args) const {
    for (const std::string& p : OutputPaths())
      EXPECT_FALSE(fs::exists(p)) << Describe(args) << ": wrote " << p;
    // No temporary files either: only the inputs, the sentinel and nothing else.
    for (const auto& entry : fs::directory_iterator(dir_)) {
      const std::string name = entry.path().filename().string();
      EXPECT_FALSE(name.rfind(".", 0) == 0 && Contains(name, "tmp"))
          << Describe(args) << ": left a temporary file " << name;
    }
  }
  void ExpectSentinelUntouched(const std::vector<std::string>& args) const {
    EXPECT_EQ(ReadText(sentinel_), kSentinelText) << Describe(args) << ": overwrote " << sentinel_;
  }
  std::string MakeSentinel() {
    sentinel_ = WriteText("existing_result.mtx", kSentinelText);
    return sentinel_;
  }

  // Every way of running each matrix command with one file argument replaced by `bad`:
  // the argument lists and, for each, the output options it uses.
  std::vector<std::vector<std::string>> MatrixCommandsWith(const std::string& bad) const {
    const std::string out = PathOf("out.mtx");
    return {
        {"lyap", "continuous", bad, good_q_, "-o", out},
        {"lyap", "continuous", good_a_, bad, "-o", out},
        {"lyap", "discrete", good_phi_, bad, "-o", out, "--json"},
        {"lyap", "continuous", good_a_, good_q_, "--e", bad, "-o", out},
        {"lyap", "continuous", bad, "--b", good_b_, "--factor", PathOf("factor_out.mtx")},
        {"lyap", "discrete", good_phi_, "--b", bad, "--factor", PathOf("factor_out.mtx")},
        {"discretize", bad, good_q_, "--dt", "0.1", "--phi", PathOf("phi_out.mtx"), "--qd",
         PathOf("qd_out.mtx")},
        {"discretize", good_a_, bad, "--dt", "0.1", "--phi", PathOf("phi_out.mtx"), "--qd",
         PathOf("qd_out.mtx")},
        {"discretize", good_a_, good_q_, "--dt", "0.1", "--g", bad, "--phi",
         PathOf("phi_out.mtx"), "--qd", PathOf("qd_out.mtx")},
        {"propagate", bad, good_q_, good_p_, "--steps", "3", "-o", out},
        {"propagate", good_phi_, bad, good_p_, "--steps", "3", "-o", out},
        {"propagate", good_phi_, good_q_, bad, "--steps", "3", "-o", out, "--json"},
        {"show", bad},
    };
  }

  static constexpr const char* kSentinelText = "an existing result that must survive\n";
  std::string good_a_, good_q_, good_b_, good_e_, good_phi_, good_p_, big_, rect_;
  std::string sentinel_;
};

TEST_F(CliHostileTest, EveryHostileMatrixFileInEveryPosition) {
  // Every file in the first file position of each command; a representative few (empty,
  // binary, huge header, non-finite, truncated) in every position of every command.
  const std::vector<std::string> everywhere = {"empty.mtx", "binary.mtx", "huge_array.mtx",
                                               "nan.mtx", "truncated.mtx"};
  for (const auto& [name, contents] : HostileMatrixFiles()) {
    const std::string bad = WriteText(name, contents);
    const bool all = std::find(everywhere.begin(), everywhere.end(), name) != everywhere.end();
    for (const std::vector<std::string>& args : MatrixCommandsWith(bad)) {
      const bool first_position = (args[0] == "lyap" && args[2] == bad && args[3] != "--b") ||
                                  (args[0] == "discretize" && args[1] == bad) ||
                                  (args[0] == "propagate" && args[1] == bad) ||
                                  args[0] == "show";
      if (!all && !first_position) continue;
      const GuardedResult r = RunGuarded(dir_, args);
      ExpectRefused(r, args, name);
      ExpectNoOutputs(args);
    }
  }
}

TEST_F(CliHostileTest, MissingFileAndDirectoryInEveryPosition) {
  fs::create_directories(dir_ / "a_directory.mtx");
  for (const std::string bad : {PathOf("does_not_exist.mtx"), PathOf("a_directory.mtx")}) {
    for (const std::vector<std::string>& args : MatrixCommandsWith(bad)) {
      const GuardedResult r = RunGuarded(dir_, args);
      ExpectRefused(r, args, fs::path(bad).filename().string());
      ExpectNoOutputs(args);
    }
  }
}

TEST_F(CliHostileTest, DimensionClashesNameTheFile) {
  const std::string out = PathOf("out.mtx");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"lyap", "continuous", rect_, good_q_, "-o", out}, "Rect.mtx"},
      {{"lyap", "continuous", good_a_, big_, "-o", out}, "Big.mtx"},
      {{"lyap", "discrete", good_phi_, rect_, "-o", out}, "Rect.mtx"},
      {{"lyap", "continuous", good_a_, good_q_, "--e", big_, "-o", out}, "Big.mtx"},
      {{"lyap", "continuous", good_a_, "--b", big_, "--factor", PathOf("factor_out.mtx")},
       "Big.mtx"},
      {{"discretize", rect_, good_q_, "--dt", "1", "--phi", PathOf("phi_out.mtx"), "--qd",
        PathOf("qd_out.mtx")},
       "Rect.mtx"},
      {{"discretize", good_a_, big_, "--dt", "1", "--phi", PathOf("phi_out.mtx"), "--qd",
        PathOf("qd_out.mtx")},
       "Big.mtx"},
      {{"discretize", good_a_, good_q_, "--g", big_, "--dt", "1", "--phi",
        PathOf("phi_out.mtx"), "--qd", PathOf("qd_out.mtx")},
       "Big.mtx"},
      {{"propagate", rect_, good_q_, good_p_, "--steps", "1", "-o", out}, "Rect.mtx"},
      {{"propagate", good_phi_, big_, good_p_, "--steps", "1", "-o", out}, "Big.mtx"},
      {{"propagate", good_phi_, good_q_, big_, "--steps", "1", "-o", out}, "Big.mtx"},
  };
  for (const auto& [args, name] : cases) {
    const GuardedResult r = RunGuarded(dir_, args);
    ExpectRefused(r, args, name);
    ExpectNoOutputs(args);
  }
}

TEST_F(CliHostileTest, BadOptionValuesNameTheOption) {
  const std::string out = PathOf("out.mtx");
  const std::string phi = PathOf("phi_out.mtx"), qd = PathOf("qd_out.mtx");
  auto discretize = [&](const std::string& dt) {
    return std::vector<std::string>{"discretize", good_a_, good_q_, "--dt", dt,
                                    "--phi", phi, "--qd", qd};
  };
  auto propagate = [&](const std::string& steps) {
    return std::vector<std::string>{"propagate", good_phi_, good_q_, good_p_,
                                    "--steps", steps, "-o", out};
  };
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {discretize("0"), "--dt"},
      {discretize("-1"), "--dt"},
      {discretize("nan"), "--dt"},
      {discretize("inf"), "--dt"},
      {discretize("1e999"), "--dt"},
      {discretize("1s"), "--dt"},
      {discretize(""), "--dt"},
      {propagate("-1"), "--steps"},
      {propagate("1.5"), "--steps"},
      {propagate("1e3"), "--steps"},
      {propagate("+3"), "--steps"},
      {propagate("99999999999999999999999999"), "--steps"},
      {propagate(""), "--steps"},
      {{"lyap", "continuous", good_a_, good_q_, "--method", "magic", "-o", out}, "magic"},
      {{"lyap", "sideways", good_a_, good_q_, "-o", out}, "sideways"},
      {{"discretize", good_a_, good_q_, "--dt", "1", "--method", "magic", "--phi", phi,
        "--qd", qd},
       "magic"},
      {{"lyap", "continuous", good_a_, good_q_, "--no-such-option", "-o", out},
       "--no-such-option"},
      {{"show", good_p_, "--precision", "0"}, "--precision"},
      {{"show", good_p_, "--precision", "18"}, "--precision"},
      {{"show", good_p_, "--precision", "six"}, "--precision"},
      {{"show", good_p_, "--top", "-1"}, "--top"},
      // Outputs that cannot work are refused before any work.
      {{"lyap", "continuous", good_a_, good_q_, "-o", PathOf("no_dir/out.mtx")}, "no_dir"},
      {{"lyap", "continuous", good_a_, good_q_, "-o", dir_.string()}, dir_.filename().string()},
      {{"propagate", good_phi_, good_q_, good_p_, "--steps", "2", "-o",
        PathOf("no_dir/out.mtx")},
       "no_dir"},
      {{"discretize", good_a_, good_q_, "--dt", "1", "--phi", PathOf("no_dir/phi.mtx"),
        "--qd", qd},
       "no_dir"},
      {{"lyap", "continuous", good_a_, good_q_, "-o", ""}, ""},
  };
  for (const auto& [args, name] : cases) {
    const GuardedResult r = RunGuarded(dir_, args);
    ExpectRefused(r, args, name);
    ExpectNoOutputs(args);
  }
}

TEST_F(CliHostileTest, RefusedRunLeavesAnExistingResultUntouched) {
  const std::string existing = MakeSentinel();
  const std::string bad = WriteText("nan.mtx", "%%MatrixMarket matrix array real general\n1 1\nnan\n");
  const std::vector<std::vector<std::string>> cases = {
      {"lyap", "continuous", good_a_, bad, "-o", existing},
      {"lyap", "continuous", bad, "--b", good_b_, "--factor", existing},
      {"lyap", "continuous", good_a_, good_q_, "--method", "magic", "-o", existing},
      {"discretize", good_a_, good_q_, "--dt", "-1", "--phi", existing, "--qd", existing},
      {"discretize", good_a_, bad, "--dt", "1", "--phi", existing, "--qd", PathOf("qd_out.mtx")},
      {"propagate", good_phi_, good_q_, bad, "--steps", "2", "-o", existing},
      {"propagate", good_phi_, good_q_, good_p_, "--steps", "x", "-o", existing},
  };
  for (const std::vector<std::string>& args : cases) {
    const GuardedResult r = RunGuarded(dir_, args);
    ExpectRefused(r, args, "");
    ExpectSentinelUntouched(args);
    ExpectNoOutputs(args);
  }
}

TEST_F(CliHostileTest, FailedSolveWritesNothing) {
  // Exit 1 and 3 are not bad input, but a failure must not write or replace a result either.
  const std::string existing = MakeSentinel();
  // Unstable Phi overflows during propagation (exit 1).
  const std::string unstable = Write("Unstable.mtx", Matrix::Identity(2, 2) * 1e10);
  GuardedResult r = RunGuarded(dir_, {"propagate", unstable, good_q_, good_p_, "--steps",
                                      "1000", "-o", existing});
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.signal, 0);
  ExpectSentinelUntouched({"propagate"});
  // F with eigenvalues +-1 has lambda_i + lambda_j = 0: no unique solution (exit 3).
  const std::string singular = Write("Singular.mtx", (Matrix(2, 2) << 1, 0, 0, -1).finished());
  r = RunGuarded(dir_, {"lyap", "continuous", singular, good_q_, "-o", existing});
  EXPECT_EQ(r.code, 3) << r.err;
  ExpectSentinelUntouched({"lyap"});
  ExpectNoOutputs({"failed solves"});
}

TEST_F(CliHostileTest, LongLinesAndManyCommentsDoNotHang) {
  // A 4 MB comment line and a million blank lines: refused or read, but quickly and calmly.
  std::string long_comment = "%%MatrixMarket matrix array real general\n%";
  long_comment.append(4 << 20, 'x');
  long_comment += "\n1 1\n-1\n";
  const std::string a = WriteText("long_comment.mtx", long_comment);
  GuardedResult r = RunGuarded(dir_, {"lyap", "continuous", a, a, "-o", PathOf("out.mtx")});
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.signal, 0);
  EXPECT_TRUE(r.code == 0 || r.code == 2) << r.err;
  fs::remove(PathOf("out.mtx"));

  std::string many_blank = "%%MatrixMarket matrix array real general\n";
  many_blank.append(1000000, '\n');
  many_blank += "1 1\n";  // then no value: truncated
  const std::string b = WriteText("many_blank.mtx", many_blank);
  r = RunGuarded(dir_, {"show", b});
  ExpectRefused(r, {"show", b}, "many_blank.mtx");
}

TEST_F(CliHostileTest, LegalButLargeSizeFailsCleanly) {
  // A coordinate file may declare a large, almost empty matrix legally. Under the address-space
  // limit, the run must end with "out of memory" (exit 1) or a size refusal (exit 2), never a
  // crash. Not under ASan: its allocator reports instead of throwing std::bad_alloc.
  if (kSanitized) GTEST_SKIP() << "needs std::bad_alloc, which ASan's allocator does not give";
  const std::string big = WriteText(
      "large.mtx", "%%MatrixMarket matrix coordinate real general\n15000 15000 1\n1 1 -1\n");
  const std::vector<std::string> args = {"lyap", "continuous", big, big, "-o", PathOf("out.mtx")};
  const GuardedResult r = RunGuarded(dir_, args);
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.signal, 0) << r.err;
  EXPECT_TRUE(r.code == 1 || r.code == 2) << r.code << " " << r.err;
  EXPECT_EQ(LineCount(r.err), 1) << r.err;
  ExpectNoOutputs(args);
}

// ------------------------------------------------------------------- model-file commands

// Bad YAML model files for the commands that read one. These commands may still be
// placeholders in this build; a command that says it is not available is skipped.
std::vector<std::pair<std::string, std::string>> HostileModelFiles() {
  std::string binary;
  for (int i = 0; i < 300; ++i) binary.push_back(static_cast<char>((i * 53 + 7) % 256));
  return {
      {"empty.yaml", ""},
      {"binary.yaml", binary},
      {"syntax.yaml", "name: [unclosed\nblocks: {\n"},
      {"not_a_map.yaml", "- 1\n- 2\n"},
      {"no_blocks.yaml", "name: m\n"},
      {"unknown_type.yaml", "name: m\nblocks:\n  - name: a\n    type: warp_drive\n"},
      {"nan.yaml",
       "name: m\nblocks:\n  - name: a\n    type: custom\n    states: [s]\n    F: [[.nan]]\n"
       "    G: [[1]]\n    Qc: [[1]]\n"},
      {"clash.yaml",
       "name: m\nblocks:\n  - name: a\n    type: custom\n    states: [s, t]\n"
       "    F: [[-1]]\n    G: [[1]]\n    Qc: [[1]]\n"},
      {"negative_variance.yaml",
       "name: m\nblocks:\n  - name: a\n    type: custom\n    states: [s]\n    F: [[-1]]\n"
       "    G: [[1]]\n    Qc: [[-1]]\n"},
      {"deep.yaml", std::string(20000, '[') + std::string(20000, ']') + "\n"},
      {"huge_block.yaml",
       "name: m\nblocks:\n  - name: a\n    type: custom\n    states: 4000000000\n"},
  };
}

bool NotAvailable(const GuardedResult& r) {
  return r.code == 1 && Contains(r.err, "not available in this build");
}

TEST_F(CliHostileTest, EveryModelCommandRefusesBadModelFiles) {
  const std::string out = PathOf("out.mtx");
  auto commands = [&](const std::string& model) {
    return std::vector<std::vector<std::string>>{
        {"model", "show", model},
        {"model", "export", model, "--dt", "1", "--dir", PathOf("export_dir")},
        {"steady", model, "-o", out},
        {"psd", model, "--csv", PathOf("out.csv")},
        {"analyze", model, "--duration", "10", "--csv", PathOf("out.csv")},
        {"simulate", model, "--runs", "4", "--duration", "1", "--csv", PathOf("out.csv")},
    };
  };
  int tested = 0;
  for (const auto& [name, contents] : HostileModelFiles()) {
    const std::string bad = WriteText(name, contents);
    for (const std::vector<std::string>& args : commands(bad)) {
      const GuardedResult r = RunGuarded(dir_, args);
      if (NotAvailable(r)) continue;
      ++tested;
      ExpectRefused(r, args, name);
      ExpectNoOutputs(args);
      EXPECT_FALSE(fs::exists(PathOf("export_dir")) && !fs::is_empty(PathOf("export_dir")))
          << Describe(args) << ": exported files from a bad model";
    }
  }
  for (const std::string missing : {PathOf("missing.yaml")}) {
    for (const std::vector<std::string>& args : commands(missing)) {
      const GuardedResult r = RunGuarded(dir_, args);
      if (NotAvailable(r)) continue;
      ++tested;
      ExpectRefused(r, args, "missing.yaml");
    }
  }
  if (tested == 0) GTEST_SKIP() << "no model-file command is available in this build yet";
}

// ------------------------------------------------------------------------------- SIGINT

// The interrupt tests never sleep to guess when covprop is ready: they wait until it has
// installed its SIGINT handler (and, below, until it is blocked reading its input), read from
// /proc/PID/status, so the signal always meets the path the test is about.
class CliInterruptTest : public CliHostileTest {
 protected:
  void SetUp() override {
    CliHostileTest::SetUp();
    if (IsSkipped()) return;
#ifdef COVPROP_CLI_PATH
    if (!test::HaveProcSignalState())
      GTEST_SKIP() << "needs /proc/PID/status signal masks to know when covprop catches SIGINT";
#endif
  }

  // A named pipe for Phi that nothing is written to: covprop blocks reading it, a run that
  // cannot stop on the cancellation flag. `ready` (for RunGuarded) is true once covprop has
  // opened it; the write end then stays open (so the read blocks, not ends) until TearDown.
  std::string BlockingInput() {
    const std::string fifo = PathOf("blocking_phi.mtx");
    if (::mkfifo(fifo.c_str(), 0600) != 0) ADD_FAILURE() << "mkfifo " << fifo << " failed";
    return fifo;
  }
  std::function<bool()> OpenedBy(const std::string& fifo) {
    return [this, fifo] {
      if (writer_ < 0) writer_ = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);  // ENXIO: no reader yet
      return writer_ >= 0;
    };
  }
  void TearDown() override {
    if (writer_ >= 0) ::close(writer_);
    writer_ = -1;
    CliHostileTest::TearDown();
  }

  int writer_ = -1;
};

TEST_F(CliInterruptTest, SigintStopsLongPropagationWithoutOutput) {
  const std::string existing = MakeSentinel();
  const std::vector<std::string> args = {"propagate", good_phi_, good_q_, good_p_, "--steps",
                                         "1000000000000", "-o", PathOf("out.mtx"), "--json"};
  // 10^12 steps never finish: one SIGINT, wherever it meets the run once the handler is in,
  // stops it through the cancellation flag (kCancelled), not the grace-period exit.
  GuardedResult r = RunGuarded(dir_, args, 1);
  EXPECT_EQ(r.interrupts_sent, 1);
  EXPECT_FALSE(r.timed_out) << "SIGINT did not stop the run";
  EXPECT_EQ(r.signal, 0) << "died of signal " << r.signal << " instead of stopping";
  EXPECT_EQ(r.code, 130) << r.err;
  EXPECT_TRUE(Contains(r.err, "interrupted: stopped before writing any result")) << r.err;
  EXPECT_FALSE(Contains(r.err, "did not stop in time")) << r.err;
  EXPECT_FALSE(fs::exists(PathOf("out.mtx")));
  ExpectNoOutputs(args);

  // Same with an existing result file: it survives.
  std::vector<std::string> over = args;
  over[7] = existing;
  r = RunGuarded(dir_, over, 1);
  EXPECT_EQ(r.interrupts_sent, 1);
  EXPECT_EQ(r.code, 130) << r.err;
  EXPECT_TRUE(Contains(r.err, "interrupted: stopped before writing any result")) << r.err;
  ExpectSentinelUntouched(over);
}

TEST_F(CliInterruptTest, SecondSigintQuitsAtOnce) {
  // Blocked reading Phi, the run cannot react to the first SIGINT; the second (sent once the
  // first was delivered) ends the process at once.
  const std::string fifo = BlockingInput();
  const std::vector<std::string> args = {"propagate", fifo, good_q_, good_p_, "--steps", "10",
                                         "-o", PathOf("out.mtx")};
  const GuardedResult r = RunGuarded(dir_, args, 2, OpenedBy(fifo));
  EXPECT_EQ(r.interrupts_sent, 2);
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.signal, 0);
  EXPECT_EQ(r.code, 130) << r.err;
  EXPECT_TRUE(Contains(r.err, "interrupted again: quitting at once")) << r.err;
  EXPECT_FALSE(Contains(r.err, "did not stop in time")) << r.err;
  EXPECT_FALSE(fs::exists(PathOf("out.mtx")));
}

TEST_F(CliInterruptTest, RunThatIgnoresTheFlagEndsAfterTheGracePeriod) {
  // One SIGINT to a run blocked reading its input: after the grace period the process ends
  // itself, still with status 130 and no output.
  const std::string fifo = BlockingInput();
  const std::vector<std::string> args = {"propagate", fifo, good_q_, good_p_, "--steps", "10",
                                         "-o", PathOf("out.mtx")};
  const GuardedResult r = RunGuarded(dir_, args, 1, OpenedBy(fifo));
  EXPECT_EQ(r.interrupts_sent, 1);
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.signal, 0);
  EXPECT_EQ(r.code, 130) << r.err;
  EXPECT_TRUE(Contains(r.err, "did not stop in time")) << r.err;
  EXPECT_FALSE(fs::exists(PathOf("out.mtx")));
}

}  // namespace
}  // namespace covprop
