#include "support.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace raycurve::test {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::filesystem::path write_file(const std::filesystem::path& p, const std::string& text) {
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out.flush()) throw std::runtime_error("cannot write " + p.string());
  return p;
}

std::filesystem::path scratch() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d =
        std::filesystem::temp_directory_path() / ("raycurve-test-" + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

std::filesystem::path scratch_file(const std::string& name, const std::string& text) {
  return write_file(scratch() / name, text);
}

ScratchDir::ScratchDir(const std::string& name) : path_(scratch() / name) {
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::filesystem::path data_path(const std::string& name) {
  return std::filesystem::path(RAYCURVE_TEST_DATA) / name;
}

Args& Args::operator+=(const Args& more) {
  insert(end(), more.begin(), more.end());
  return *this;
}

Args operator+(Args a, const Args& b) {
  a += b;
  return a;
}

std::ostream& operator<<(std::ostream& out, const Args& args) {
  for (size_t i = 0; i < args.size(); ++i) out << (i ? " " : "") << args[i];
  return out;
}

Started::Started(const Args& argv, const RunOptions& options) {
  if (argv.empty()) throw std::invalid_argument("run_program: no program");
  static unsigned serial = 0;
  const std::string n = std::to_string(++serial);
  out_ = scratch() / ("stdout." + n);
  err_ = scratch() / ("stderr." + n);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::fflush(stdout);  // nothing of this process's buffers is written twice by the child
  std::fflush(stderr);
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("run_program: fork failed");
  if (pid_ == 0) {
    for (int s : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) std::signal(s, SIG_DFL);
    for (const std::string& e : options.env) putenv(const_cast<char*>(e.c_str()));
    const int in = open(options.input.c_str(), O_RDONLY);
    const int out = open(out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = open(err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0 || dup2(in, 0) < 0 || dup2(out, 1) < 0 || dup2(err, 2) < 0) _exit(126);
    execvp(args[0], args.data());
    _exit(127);
  }
}

Started::~Started() {
  if (!waited_) {
    kill(pid_, SIGKILL);
    waitpid(pid_, &wait_status_, 0);
  }
  std::error_code ec;
  std::filesystem::remove(out_, ec);
  std::filesystem::remove(err_, ec);
}

bool Started::ended() {
  if (!waited_ && waitpid(pid_, &wait_status_, WNOHANG) == pid_) waited_ = true;
  return waited_;
}

Result Started::wait() {
  if (!waited_) {
    while (waitpid(pid_, &wait_status_, 0) < 0 && errno == EINTR) {
    }
    waited_ = true;
  }
  const int status = WIFEXITED(wait_status_)     ? WEXITSTATUS(wait_status_)
                     : WIFSIGNALED(wait_status_) ? 128 + WTERMSIG(wait_status_)
                                                 : 128;
  return {status, wait_status_, slurp(out_), slurp(err_)};
}

Result run_program(const Args& argv, const RunOptions& options) {
  Started program(argv, options);
  return program.wait();
}

Args words(const std::string& line) {
  Args out;
  std::istringstream in(line);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

Result run(const Args& args, const RunOptions& options) {
  return run_program(Args{RAYCURVE_BINARY} + args, options);
}

std::string schema_violation(const std::filesystem::path& report) {
  const Result r = run_program(
      {"/usr/bin/python3", std::string(RAYCURVE_SOURCE_DIR) + "/reports/validate.py", report.string()});
  return r.status == 0 ? "" : r.out + r.err;
}

}  // namespace raycurve::test
