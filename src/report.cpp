#include "raycurve/report.hpp"

#include <fcntl.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <streambuf>
#include <vector>

#include "raycurve/error.hpp"
#include "raycurve/sim/cache.hpp"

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

}  // namespace

const nlohmann::json* json_at(const nlohmann::json& j, std::initializer_list<const char*> keys) {
  return json_at(j, std::span<const char* const>(keys.begin(), keys.size()));
}

const nlohmann::json* json_at(const nlohmann::json& j, std::span<const char* const> keys) {
  const nlohmann::json* v = &j;
  for (const char* k : keys) {
    if (!v->is_object()) return nullptr;
    const auto it = v->find(k);
    if (it == v->end()) return nullptr;
    v = &*it;
  }
  return v;
}

std::string field_name(std::span<const char* const> keys) {
  std::string out;
  for (const char* k : keys) out.append(out.empty() ? "" : ".").append(k);
  return out;
}

std::string value_text(const nlohmann::json* v) {
  return !v || v->is_null() ? std::string("-") : v->is_string() ? v->get<std::string>() : v->dump();
}

const nlohmann::json* json_number(const nlohmann::json& j, std::initializer_list<const char*> keys) {
  const nlohmann::json* v = json_at(j, keys);
  return v && v->is_number() ? v : nullptr;
}

nlohmann::json l1_relative_errors(const nlohmann::json& simulated, double l1d_fills) {
  nlohmann::json err = nlohmann::json::object();
  if (!(l1d_fills > 0) || !simulated.is_object()) return err;
  for (const auto& [policy, levels] : simulated.items()) {
    const nlohmann::json* l1 = json_at(levels, {"L1", "misses"});
    if (l1 && is_count(*l1)) err[policy] = {{"L1_vs_l1d_fills", (l1->get<double>() - l1d_fills) / l1d_fills}};
  }
  return err;
}

bool is_count(const nlohmann::json& v) {
  return v.is_number_unsigned() || (v.is_number_integer() && v.get<int64_t>() >= 0);
}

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
          {"simulator_kernels", sim::sim_uses_avx512() ? "avx512f" : "build"},
          {"git_commit", build_commit()},
          {"raycurve_version", raycurve_version()}};
}

const char* raycurve_version() {
  return RAYCURVE_VERSION;
}

std::string default_report_path(const std::string& dir) {
  return (std::filesystem::path(dir) / (host_name() + "-" + utc_now("%Y%m%dT%H%M%SZ") + ".json")).string();
}

// Buffered writes to a file descriptor that keep the first error's errno (an ofstream loses it).
class AtomicFile::Buffer final : public std::streambuf {
 public:
  explicit Buffer(int fd) : fd_(fd), data_(size_t{1} << 16) {
    setp(data_.data(), data_.data() + data_.size());
  }
  int fd() const { return fd_; }
  int error() const { return error_; }
  void closed() { fd_ = -1; }

 protected:
  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (n < epptr() - pptr()) {
      std::memcpy(pptr(), s, size_t(n));
      pbump(int(n));
      return n;
    }
    return drain() && put(s, size_t(n)) ? n : 0;
  }
  int sync() override { return drain() ? 0 : -1; }

 private:
  bool drain() {
    const bool ok = put(pbase(), size_t(pptr() - pbase()));
    setp(data_.data(), data_.data() + data_.size());
    return ok;
  }
  bool put(const char* p, size_t left) {
    while (left > 0 && error_ == 0) {
      const ssize_t n = ::write(fd_, p, left);
      if (n < 0) {
        if (errno != EINTR) error_ = errno;
        continue;
      }
      p += n;
      left -= size_t(n);
    }
    return error_ == 0;
  }
  int fd_;
  int error_ = 0;
  std::vector<char> data_;
};

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  namespace fs = std::filesystem;
  const fs::path target(path_);
  std::error_code ec;
  if (target.has_parent_path()) {
    for (fs::path p = target.parent_path(); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
      created_.push_back(p.string());
      if (p == p.parent_path()) break;
    }
    fs::create_directories(target.parent_path(), ec);
    if (ec) {
      discard();
      throw InputError("cannot write " + path_ + ": " + ec.message());
    }
  }
  if (fs::is_directory(target, ec)) {
    discard();
    throw InputError("cannot write " + path_ + ": it is a directory");
  }
  temporary_ = path_ + ".tmp." + std::to_string(getpid());
  const int fd = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    discard();
    throw InputError("cannot write " + path_ + ": " + std::strerror(err));
  }
  buffer_ = std::make_unique<Buffer>(fd);
  stream_ = std::make_unique<std::ostream>(buffer_.get());
}

AtomicFile::~AtomicFile() {
  if (!committed_) discard();
}

void AtomicFile::discard() {
  if (buffer_ && buffer_->fd() >= 0) {
    ::close(buffer_->fd());
    buffer_->closed();
  }
  if (!temporary_.empty()) ::unlink(temporary_.c_str());
  for (const std::string& dir : created_) {  // deepest first; a folder something else filled stays
    std::error_code ec;
    std::filesystem::remove(dir, ec);
  }
  created_.clear();
}

void AtomicFile::fail(int error) {
  discard();
  committed_ = true;  // nothing left to clean up
  throw InputError("cannot write " + path_ + ": " + std::strerror(error));
}

void AtomicFile::commit() {
  stream_->flush();
  if (buffer_->error() != 0) fail(buffer_->error());
  if (!*stream_) fail(EIO);
  if (::fsync(buffer_->fd()) != 0) fail(errno);
  const int fd = buffer_->fd();
  buffer_->closed();
  if (::close(fd) != 0) fail(errno);
  if (::rename(temporary_.c_str(), path_.c_str()) != 0) fail(errno);
  committed_ = true;
}

void write_file_atomically(const std::string& path, const std::string& contents) {
  AtomicFile file(path);
  file.stream().write(contents.data(), std::streamsize(contents.size()));
  file.commit();
}

}  // namespace raycurve
