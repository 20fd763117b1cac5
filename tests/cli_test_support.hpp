#pragma once
// Shared harness of the command tests: run the built covprop binary (COVPROP_CLI_PATH) with
// stdin from /dev/null and stdout/stderr captured in files, plus small output checks.

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "covprop/core/types.hpp"
#include "test_paths.hpp"

namespace covprop::test {

namespace fs = std::filesystem;

struct RunResult {
  int code = -1;  // exit status; -signal when killed by a signal
  std::string out;
  std::string err;
  double seconds = 0.0;  // wall-clock time of the run, measured here
};

inline std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Tiny local writer (independent of the library's): array general, 17 significant digits.
inline void WriteMatrixFile(const fs::path& path, const Matrix& m) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr) << path;
  std::fprintf(f, "%%%%MatrixMarket matrix array real general\n%ld %ld\n",
               static_cast<long>(m.rows()), static_cast<long>(m.cols()));
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i) std::fprintf(f, "%.17g\n", m(i, j));
  std::fclose(f);
}

inline double RelErr(const Matrix& x, const Matrix& ref) { return (x - ref).norm() / ref.norm(); }

inline bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

inline int LineCount(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

// Value of a numeric JSON member written as "key": value (NaN for null or a missing key).
inline double JsonNumber(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\": ";
  const size_t at = json.find(tag);
  if (at == std::string::npos) return std::nan("");
  const char* begin = json.c_str() + at + tag.size();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  return end == begin ? std::nan("") : v;
}

// A time the tool reports (JSON "seconds", ...) is a duration inside the run that printed it:
// between 0 and the wall-clock time the test measured around the whole process.
inline void ExpectReportedTimeWithin(double reported, double wall_seconds, const char* key) {
  EXPECT_TRUE(reported >= 0.0 && reported <= wall_seconds)
      << key << " = " << reported << " s, but the whole run took " << wall_seconds << " s";
}

// A diagnostic is exactly one line, "covprop: ...".
inline void ExpectOneErrorLine(const RunResult& r) {
  EXPECT_EQ(LineCount(r.err), 1) << "stderr: " << r.err;
  EXPECT_FALSE(r.err.empty() || r.err.back() != '\n') << "stderr: " << r.err;
  EXPECT_EQ(r.err.rfind("covprop: ", 0), 0u) << "stderr: " << r.err;
}

// A diagnostic after warnings: every line but the last is "warning: ...", the last "covprop: ...".
inline void ExpectErrorLineAfterWarnings(const RunResult& r) {
  EXPECT_FALSE(r.err.empty() || r.err.back() != '\n') << "stderr: " << r.err;
  const std::size_t last = r.err.rfind('\n', r.err.size() >= 2 ? r.err.size() - 2 : 0);
  const std::size_t start = last == std::string::npos ? 0 : last + 1;
  EXPECT_EQ(r.err.compare(start, 9, "covprop: "), 0) << "stderr: " << r.err;
  for (std::size_t pos = 0; pos < start;) {
    EXPECT_EQ(r.err.compare(pos, 9, "warning: "), 0) << "stderr: " << r.err;
    pos = r.err.find('\n', pos) + 1;
  }
}

#ifdef COVPROP_CLI_PATH
// Starts covprop with `args`: stdin /dev/null, stdout and stderr to the given files. `in_child`
// runs in the child just before exec (environment, resource limits). Returns the child's pid
// (<= 0 when fork failed; a child that cannot exec exits 127).
inline pid_t SpawnCovprop(const std::vector<std::string>& args, const std::string& out_path,
                          const std::string& err_path, void (*in_child)() = nullptr) {
  std::vector<std::string> all = {COVPROP_CLI_PATH};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int in = ::open("/dev/null", O_RDONLY);
    const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0) ::_exit(127);
    ::dup2(in, 0);
    ::dup2(out, 1);
    ::dup2(err, 2);
    // SIGINT as a fresh process has it, whatever the test runner's disposition and mask (a
    // background job may have it ignored or blocked, and both survive exec).
    ::signal(SIGINT, SIG_DFL);
    sigset_t unblock;
    sigemptyset(&unblock);
    sigaddset(&unblock, SIGINT);
    ::sigprocmask(SIG_UNBLOCK, &unblock, nullptr);
    if (in_child) in_child();
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  EXPECT_GT(pid, 0) << "fork failed";
  return pid;
}

// Signal state of a running process from /proc/PID/status (Linux): SIGINT's bit in the
// caught (SigCgt) and pending (SigPnd, ShdPnd) masks. What the interrupt tests wait on instead
// of sleeping: a handler that is installed, a signal that was delivered.
struct SigintState {
  bool readable = false;  // the file was read and the process is not a zombie
  bool caught = false;    // a SIGINT handler is installed
  bool pending = false;   // a SIGINT was sent and not yet delivered
};

inline SigintState ReadSigintState(pid_t pid) {
  SigintState s;
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  if (!in) return s;
  const unsigned long long bit = 1ULL << (SIGINT - 1);
  bool have_caught = false, zombie = false;
  std::string line;
  while (std::getline(in, line)) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = line.substr(0, colon);
    const std::string value = line.substr(colon + 1);
    if (key == "State") zombie = value.find('Z') != std::string::npos;
    if (key != "SigCgt" && key != "SigPnd" && key != "ShdPnd") continue;
    const unsigned long long mask = std::strtoull(value.c_str(), nullptr, 16);
    if (key == "SigCgt") {
      s.caught = (mask & bit) != 0;
      have_caught = true;
    } else if (mask & bit) {
      s.pending = true;
    }
  }
  s.readable = have_caught && !zombie;
  return s;
}

// True when this system shows signal masks in /proc (the interrupt tests need them).
inline bool HaveProcSignalState() { return ReadSigintState(::getpid()).readable; }

// Whether the next SIGINT (the `sent`-th before it) may be sent now: covprop has installed its
// handler, and every earlier SIGINT has been delivered (standard signals do not queue: two
// sent before the first is delivered would be one).
inline bool ReadyForSigint(pid_t pid, int sent) {
  const SigintState s = ReadSigintState(pid);
  return s.readable && s.caught && (sent == 0 || !s.pending);
}
#endif

// Runs covprop with `args`; the capture files live in `dir` and are removed afterwards.
inline RunResult RunCovprop(const fs::path& dir, const std::vector<std::string>& args) {
  RunResult r;
#ifdef COVPROP_CLI_PATH
  const std::string out_path = (dir / "stdout.txt").string();
  const std::string err_path = (dir / "stderr.txt").string();
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = SpawnCovprop(args, out_path, err_path);
  if (pid <= 0) return r;
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  EXPECT_GE(r.code, 0) << "covprop was killed by signal " << -r.code;
  r.out = ReadText(out_path);
  r.err = ReadText(err_path);
  fs::remove(out_path);
  fs::remove(err_path);
#else
  (void)dir;
  (void)args;
#endif
  return r;
}

// Fixture of the command tests: a fresh directory per test for inputs, outputs and captures;
// skips the test when the tool is not built (COVPROP_BUILD_CLI=OFF).
class CliFixture : public ::testing::Test {
 protected:
  void SetUp() override {
#ifndef COVPROP_CLI_PATH
    GTEST_SKIP() << "covprop command-line tool not built (COVPROP_BUILD_CLI=OFF)";
#else
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("covprop_cli_" + std::to_string(::getpid()) + "_" +
                                        info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
#endif
  }
  void TearDown() override {
    std::error_code ec;
    if (!dir_.empty()) fs::remove_all(dir_, ec);
  }

  std::string PathOf(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const Matrix& m) {
    WriteMatrixFile(dir_ / name, m);
    return PathOf(name);
  }
  std::string WriteText(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return PathOf(name);
  }
  bool Exists(const std::string& path) const { return fs::exists(path); }
  // Runs covprop with `args`; stdin is /dev/null, stdout and stderr go to files.
  RunResult Run(const std::vector<std::string>& args) { return RunCovprop(dir_, args); }

  fs::path dir_;
};

}  // namespace covprop::test
