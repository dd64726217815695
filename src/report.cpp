#include "raycurve/report.hpp"

#include <fcntl.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "raycurve/error.hpp"

#ifndef RAYCURVE_BUILD_TYPE
#define RAYCURVE_BUILD_TYPE "unknown"
#endif
#ifndef RAYCURVE_BUILD_FLAGS
#define RAYCURVE_BUILD_FLAGS ""
#endif
#ifndef RAYCURVE_VERSION
#define RAYCURVE_VERSION "0"
#endif

namespace raycurve {

namespace {

std::string utc_now(const char* format) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, format, &tm);
  return buf;
}

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0 || buf[0] == 0) return "unknown-host";
  return buf;
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  }
  return "unknown";
}

// The commit the binary was built from, read at run time from the source tree it was configured in
// ("-dirty" when that tree has uncommitted changes); "unknown" outside a git checkout.
std::string git_commit() {
#ifdef RAYCURVE_SOURCE_DIR
  const std::string cmd = std::string("git -C '") + RAYCURVE_SOURCE_DIR +
                          "' describe --always --dirty --abbrev=12 --match=NONE 2>/dev/null";
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[128] = {};
    const bool ok = std::fgets(buf, sizeof buf, p) != nullptr;
    pclose(p);
    if (ok) {
      std::string s = buf;
      while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
      if (!s.empty()) return s;
    }
  }
#endif
  return "unknown";
}

}  // namespace

nlohmann::json report_context() {
  utsname u{};
  std::string kernel = "unknown";
  if (uname(&u) == 0) kernel = std::string(u.sysname) + " " + u.release;
  return {{"date", utc_now("%Y-%m-%dT%H:%M:%SZ")},
          {"host", host_name()},
          {"cpu", cpu_model()},
          {"kernel", kernel},
          {"compiler", std::string("g++ ") + __VERSION__},
          {"flags", RAYCURVE_BUILD_FLAGS},
          {"build_type", RAYCURVE_BUILD_TYPE},
          {"git_commit", git_commit()},
          {"raycurve_version", RAYCURVE_VERSION}};
}

std::string default_report_path(const std::string& dir) {
  return (std::filesystem::path(dir) / (host_name() + "-" + utc_now("%Y%m%dT%H%M%SZ") + ".json")).string();
}

void write_file_atomically(const std::string& path, const std::string& contents) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) {
    fs::create_directories(target.parent_path(), ec);
    if (ec) throw InputError("cannot write " + path + ": " + ec.message());
  }
  if (fs::is_directory(target, ec)) throw InputError("cannot write " + path + ": it is a directory");
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError("cannot write " + path + ": " + std::strerror(errno));
  auto fail = [&](int err) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw InputError("cannot write " + path + ": " + std::strerror(err));
  };
  const char* p = contents.data();
  size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(errno);
    }
    p += n;
    left -= size_t(n);
  }
  if (::fsync(fd) != 0) fail(errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError("cannot write " + path + ": " + std::strerror(err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError("cannot write " + path + ": " + std::strerror(err));
  }
}

}  // namespace raycurve
