// What the test programs share: reading a file whole, a scratch directory of the test program's own,
// and running a program from an argv vector (no shell: each argument reaches the program as written).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <initializer_list>
#include <ostream>
#include <string>
#include <vector>

namespace raycurve::test {

// The file's bytes; "" where it cannot be read.
std::string slurp(const std::filesystem::path& p);

// Writes `text` to `p` (replacing it, its directories made where missing) and returns `p`.
std::filesystem::path write_file(const std::filesystem::path& p, const std::string& text);

// This test program's scratch directory (under the system's temporary directory, one per process), made
// on first use.
std::filesystem::path scratch();

// A file `name` of the scratch directory with `text` written to it: its path.
std::filesystem::path scratch_file(const std::string& name, const std::string& text);

// A fresh, empty directory `name` of the scratch directory, removed with the object.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name);
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  ~ScratchDir();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// A file of tests/data/ (the fixtures): its path.
std::filesystem::path data_path(const std::string& name);

// A program's arguments; `+` joins two lists, and a path converts to its text.
class Args : public std::vector<std::string> {
 public:
  Args() = default;
  Args(std::initializer_list<std::string> args) : std::vector<std::string>(args) {}
  Args(std::vector<std::string> args) : std::vector<std::string>(std::move(args)) {}
  Args& operator+=(const Args& more);
};
Args operator+(Args a, const Args& b);
// The arguments joined by spaces, for a test's messages.
std::ostream& operator<<(std::ostream& out, const Args& args);

struct RunOptions {
  std::vector<std::string> env;               // NAME=VALUE set for the program, on top of this process's
  std::filesystem::path input = "/dev/null";  // its standard input
};

struct Result {
  int status = 0;       // the exit status; 128 + the signal where a signal ended it
  int wait_status = 0;  // as waitpid gave it
  std::string out, err;
};

// A program started with its output going to files of the scratch directory; wait() collects it. The
// signals that Catch2 handles are back at their defaults in the program.
class Started {
 public:
  Started(const Args& argv, const RunOptions& options = {});
  Started(const Started&) = delete;
  Started& operator=(const Started&) = delete;
  ~Started();
  pid_t pid() const { return pid_; }
  // What it has written to stderr so far.
  std::string err_so_far() const { return slurp(err_); }
  // Whether it has ended (without waiting); wait() then returns at once.
  bool ended();
  Result wait();

 private:
  pid_t pid_ = -1;
  bool waited_ = false;
  int wait_status_ = 0;
  std::filesystem::path out_, err_;
};

// argv[0] found on PATH where it has no '/', run to its end.
Result run_program(const Args& argv, const RunOptions& options = {});

// The words of a literal command line, split at spaces: "run --quick" -> {"run", "--quick"}. No quoting
// and nothing expanded; an argument with a space in it is given in an Args list.
Args words(const std::string& line);

// The raycurve binary of this build, as users run it.
Result run(const Args& args, const RunOptions& options = {});

// reports/validate.py on a report (against reports/schema.json, or crosscheck.schema.json for a
// cross-check's): "" when valid, else what it said.
std::string schema_violation(const std::filesystem::path& report);

}  // namespace raycurve::test
