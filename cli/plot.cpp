#include "plot.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <system_error>

namespace covprop::cli {
namespace {

bool WriteAll(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

// The script as a temporary file (gnuplot's standard input would have to be fed while its
// output is read); "" when it cannot be written.
std::string WriteScript(const std::string& script) {
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
  std::string name =
      ((ec ? std::filesystem::path("/tmp") : dir) / "covprop-plot-XXXXXX.gp").string();
  const int fd = ::mkstemps(name.data(), 3);
  if (fd < 0) return "";
  const bool ok = WriteAll(fd, script);
  if (::close(fd) != 0 || !ok) {
    ::unlink(name.c_str());
    return "";
  }
  return name;
}

}  // namespace

std::string FindOnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::stringstream ss(path);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    const std::string candidate = dir + "/" + program;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

std::string GnuplotQuote(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += (c == '\'') ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string GnuplotDatablock(const std::string& name, const std::string& lines) {
  return "$" + name + " << EOD\n" + lines + "EOD\n";
}

bool RunGnuplot(const std::string& gnuplot, const std::string& script, std::string* image) {
  image->clear();
  const std::string file = WriteScript(script);
  if (file.empty()) return false;
  int out[2];
  if (::pipe(out) != 0) {
    ::unlink(file.c_str());
    return false;
  }
  const pid_t pid = ::fork();
  if (pid == 0) {
    // The child: standard output to the pipe, nothing in, messages discarded.
    const int null = ::open("/dev/null", O_RDWR);
    ::dup2(out[1], STDOUT_FILENO);
    if (null >= 0) {
      ::dup2(null, STDIN_FILENO);
      ::dup2(null, STDERR_FILENO);
    }
    ::close(out[0]);
    ::close(out[1]);
    const char* argv[] = {"gnuplot", file.c_str(), nullptr};
    ::execv(gnuplot.c_str(), const_cast<char* const*>(argv));
    ::_exit(127);
  }
  ::close(out[1]);
  bool ok = pid > 0;
  char buf[1 << 16];
  while (ok) {
    const ssize_t n = ::read(out[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    image->append(buf, static_cast<size_t>(n));
  }
  ::close(out[0]);
  int status = 0;
  if (pid > 0) {
    while (::waitpid(pid, &status, 0) < 0) {
      if (errno != EINTR) {
        ok = false;
        break;
      }
    }
  }
  ::unlink(file.c_str());
  return ok && WIFEXITED(status) && WEXITSTATUS(status) == 0 && !image->empty();
}

}  // namespace covprop::cli
