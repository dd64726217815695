#include "cli.hpp"

#include <sys/ioctl.h>
#include <unistd.h>
#include <csignal>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <tuple>

#include <nlohmann/json.hpp>

#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/error.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/text.hpp"

namespace raycurve::cli {

namespace {

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

size_t help_width() {
  if (const char* c = std::getenv("COLUMNS"); c && *c) {
    char* end = nullptr;
    const long v = std::strtol(c, &end, 10);
    if (*end == '\0' && v > 0) return size_t(std::clamp(v, 60L, 200L));
  }
  winsize ws{};
  if (isatty(STDOUT_FILENO) && ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0)
    return std::clamp<size_t>(ws.ws_col, 60, 200);
  return 100;
}

std::string wrap_text(const std::string& text, size_t width, size_t indent, size_t first) {
  // Paragraphs and kept breaks first: a break stays before an indented line or after a line ending in
  // ':', and before or after an empty line; any other joins its lines with a space.
  std::vector<std::string> in = split(text, '\n'), lines;
  for (size_t i = 0; i < in.size(); ++i) {
    const bool keep =
        i == 0 || in[i].empty() || in[i - 1].empty() || in[i][0] == ' ' || in[i - 1].back() == ':';
    if (keep)
      lines.push_back(in[i]);
    else
      lines.back() += (lines.back().back() == ' ' ? "" : " ") + in[i];
  }
  std::string out;
  size_t column = first;  // where the first line starts (after a left column)
  for (size_t l = 0; l < lines.size(); ++l) {
    const std::string& line = lines[l];
    const size_t lead = line.find_first_not_of(' ') == std::string::npos ? 0 : line.find_first_not_of(' ');
    if (l > 0) out += "\n" + std::string(indent, ' '), column = indent;
    // Words, greedily; a continuation of an indented line keeps its indent.
    size_t at = column;
    bool line_start = true;
    for (size_t i = 0; i < line.size();) {
      if (line_start && i == 0 && lead) {
        out += line.substr(0, lead), at += lead, i = lead;
        continue;
      }
      const size_t end = std::min(line.find(' ', i), line.size());
      const std::string word = line.substr(i, end - i);
      if (!line_start && at + 1 + word.size() > width) {
        out += "\n" + std::string(indent + lead, ' ');
        at = indent + lead;
        line_start = true;
      }
      if (!line_start) out += ' ', ++at;
      out += word;
      at += word.size();
      line_start = false;
      i = end < line.size() ? end + 1 : end;
    }
  }
  return out;
}

std::string HelpFormatter::make_option(const CLI::Option* opt, bool is_positional) const {
  return two_columns(make_option_name(opt, is_positional) + make_option_opts(opt), make_option_desc(opt));
}

std::string HelpFormatter::make_subcommand(const CLI::App* sub) const {
  return two_columns(sub->get_display_name(true), sub->get_description());
}

std::string HelpFormatter::make_description(const CLI::App* app) const {
  const std::string d = CLI::Formatter::make_description(app);
  return d.empty() ? d : wrap_text(d.substr(0, d.size() - 1), width_, 0, 0) + "\n";
}

std::string HelpFormatter::make_footer(const CLI::App* app) const {
  const std::string f = app->get_footer();
  return f.empty() ? f : wrap_text(f, width_, 0, 0) + "\n";
}

std::string HelpFormatter::two_columns(const std::string& left, const std::string& text) const {
  const size_t column = get_column_width();
  std::string out = "  " + left;
  if (text.empty()) return out + "\n";
  if (out.size() + 2 > column)
    out += "\n" + std::string(column, ' ');
  else
    out += std::string(column - out.size(), ' ');
  return out + wrap_text(text, width_, column, column) + "\n";
}

CLI::Option* add_old_name(CLI::App* sub, const std::string& old_name, std::string& value,
                          const std::string& current) {
  return sub->add_option(old_name, value, "The older name of " + current)->group("");
}

uint64_t parse_uint(const std::string& text, const std::string& option, uint64_t min, uint64_t max) {
  uint64_t v = 0;
  const char* first = text.data();
  const char* last = first + text.size();
  const auto [ptr, ec] = std::from_chars(first, last, v);
  const std::string range = std::to_string(min) + ".." + std::to_string(max);
  if (text.empty() || ec == std::errc::invalid_argument || ptr != last)
    throw UsageError(option + ": '" + text + "' is not a whole number (expected " + range + ")");
  if (ec == std::errc::result_out_of_range || v < min || v > max)
    throw UsageError(option + ": " + text + " is out of range (expected " + range + ")");
  return v;
}

std::vector<uint32_t> parse_uint_list(const std::string& text, const std::string& option, uint32_t min,
                                      uint32_t max) {
  std::vector<uint32_t> out;
  for (const std::string& part : split(text, ','))
    out.push_back(uint32_t(parse_uint(part, option, min, max)));
  return out;
}

namespace {
std::string number_text(float x) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", double(x));
  return b;
}
}  // namespace

float parse_float(const std::string& text, const std::string& option, float lo, float hi) {
  float v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v))
    throw UsageError(option + ": '" + text + "' is not a finite number");
  if (v < lo || v > hi)
    throw UsageError(option + ": " + text + " is out of range (expected " + number_text(lo) + " .. " +
                     number_text(hi) + ")");
  return v;
}

std::vector<float> parse_float_list(const std::string& text, const std::string& option, float lo, float hi) {
  std::vector<float> out;
  for (const std::string& part : split(text, ',')) out.push_back(parse_float(part, option, lo, hi));
  return out;
}

Coord3 parse_coord3(const std::string& text, const std::string& option, uint32_t max) {
  const auto parts = split(text, ',');
  if (parts.size() != 3) throw UsageError(option + ": '" + text + "' is not X,Y,Z");
  return {uint32_t(parse_uint(parts[0], option, 0, max)), uint32_t(parse_uint(parts[1], option, 0, max)),
          uint32_t(parse_uint(parts[2], option, 0, max))};
}

void add_all(CLI::App& app, Action& action) {
  add_run(app, action);
  add_curve(app, action);
  add_coherence(app, action);
  add_simulate(app, action);
  add_render(app, action);
  add_probe(app, action);
  add_compare(app, action);
  add_summary(app, action);
  add_crosscheck(app, action);
}

void parse_image(const std::string& text, uint32_t max, int* width, int* height) {
  const auto wh = parse_uint_list(text, "--image", 1, max);
  if (wh.size() != 2) throw UsageError("--image: '" + text + "' is not W,H");
  *width = int(wh[0]);
  *height = int(wh[1]);
}

bool parse_scene(const std::string& s, std::string& out) {
  if (s != "brain" && s != "engine" && s != "vessels") return false;
  out = s;
  return true;
}

Dims parse_dims(const std::string& text, const std::string& option) {
  const auto parts = split(text, ',');
  if (parts.size() != 3) throw UsageError(option + ": '" + text + "' is not X,Y,Z");
  const uint64_t max = uint64_t{1} << kMaxOrder;
  return {uint32_t(parse_uint(parts[0], option, 1, max)), uint32_t(parse_uint(parts[1], option, 1, max)),
          uint32_t(parse_uint(parts[2], option, 1, max))};
}

std::vector<LayoutKind> parse_layouts(const std::string& text, const std::string& option) {
  std::vector<LayoutKind> out;
  for (const std::string& part : split(text, ',')) {
    const auto k = parse_layout_kind(part);
    if (!k)
      throw UsageError(option + ": unknown layout '" + part +
                       "' (expected scanline, morton, hilbert or bricked)");
    out.push_back(*k);
  }
  return out;
}

std::vector<uint64_t> parse_size_list(const std::string& text, const std::string& option) {
  std::vector<uint64_t> out;
  for (const std::string& part : split(text, ',')) {
    try {
      out.push_back(sim::parse_size(part));
    } catch (const sim::SpecError&) {
      throw UsageError(option + ": '" + part +
                       "' is not a size (a whole number of bytes, or with K, M or G)");
    }
    if (out.back() == 0) throw UsageError(option + ": a size of 0 bytes");
  }
  return out;
}

namespace {

std::atomic<bool> g_stop_requested{false};
std::atomic<int> g_stop_signal{0};
constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP};
struct sigaction g_previous[3];

extern "C" void on_stop_signal(int sig) {
  if (g_stop_requested.exchange(true)) {  // the second: at once, by the signal itself
    ::signal(sig, SIG_DFL);
    ::raise(sig);
    return;
  }
  g_stop_signal = sig;
}

}  // namespace

StopSignals::StopSignals() {
  g_stop_requested = false;
  g_stop_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  for (size_t i = 0; i < 3; ++i) sigaction(kStopSignals[i], &sa, &g_previous[i]);
}

StopSignals::~StopSignals() {
  for (size_t i = 0; i < 3; ++i) sigaction(kStopSignals[i], &g_previous[i], nullptr);
}

const std::atomic<bool>* StopSignals::requested() const {
  return &g_stop_requested;
}

int StopSignals::signal() const {
  return g_stop_signal.load();
}

Progress::Progress(std::string label, double log_every, bool quiet)
    : label_(std::move(label)),
      terminal_(isatty(STDERR_FILENO) == 1),
      enabled_(!quiet && (log_every >= 0 || terminal_)),
      log_every_(log_every),
      start_(now_seconds()) {}

void Progress::update(size_t done, size_t total, const std::string& what) {
  draw(done, total, what, -1);
}

void Progress::update(size_t done, size_t total, double fraction) {
  draw(done, total, "", std::clamp(fraction, 0.0, 1.0));
}

// `fraction` below 0: paced by the steps.
void Progress::draw(size_t done, size_t total, const std::string& what, double fraction) {
  if (!enabled_) return;
  const double now = now_seconds(), elapsed = now - start_;
  // A tenth of a second between lines at most, so that callers may report every small step (a render's
  // tiles) without the terminal's writes costing more than the step; a new stage is always shown.
  if (drawn_ && done < total && what == what_ && now - drawn_at_ < (terminal_ ? 0.1 : log_every_)) return;
  // Off a terminal the same step is not logged twice (a stage aside).
  if (!terminal_ && drawn_ && done == logged_done_ && what == what_) return;
  logged_done_ = done;
  what_ = what;
  // The estimate is the pace since the first line, so that what came before it (a volume built, the
  // machine's caches chased) does not count as a step's time.
  if (!drawn_) first_at_ = now, first_done_ = done, first_fraction_ = fraction;
  drawn_at_ = now;
  // Stages (probe's) differ in length, so they get no estimate. A line ends by clearing the rest of the
  // terminal's line (stderr is one), where a longer one stood before.
  char left[64] = ", estimating";
  if (!what.empty())
    std::snprintf(left, sizeof left, " %s", what.c_str());  // cut at 60 characters
  else if (fraction >= 0 && fraction > first_fraction_)
    std::snprintf(left, sizeof left, ", about %.1f s left",
                  (now - first_at_) / (fraction - first_fraction_) * (1 - fraction));
  else if (fraction < 0 && done > first_done_ && total >= done)
    std::snprintf(left, sizeof left, ", about %.1f s left",
                  (now - first_at_) / double(done - first_done_) * double(total - done));
  if (terminal_)
    std::fprintf(stderr, "\r%s: %zu/%zu, %.1f s elapsed%s\x1b[K", label_.c_str(), done, total, elapsed, left);
  else
    std::fprintf(stderr, "%s: %zu/%zu, %.1f s elapsed%s\n", label_.c_str(), done, total, elapsed, left);
  std::fflush(stderr);
  drawn_ = true;
}

void Progress::finish() {
  if (enabled_ && drawn_ && terminal_) std::fprintf(stderr, "\r\x1b[K");
  drawn_ = false;
}

void print_coherence_tables(const std::vector<CoherenceRow>& rows, const CoherenceOptions& o) {
  // Group by dims, then radius x layout.
  std::map<std::tuple<uint32_t, uint32_t, uint32_t>, std::vector<const CoherenceRow*>> by_dims;
  for (const auto& r : rows) by_dims[{r.dims.x, r.dims.y, r.dims.z}].push_back(&r);
  for (const auto& entry : by_dims) {
    const auto& dims = entry.first;
    const auto& group = entry.second;
    std::vector<LayoutKind> layouts;
    std::vector<uint32_t> radii;
    for (const CoherenceRow* r : group) {
      if (std::find(layouts.begin(), layouts.end(), r->layout) == layouts.end()) layouts.push_back(r->layout);
      if (std::find(radii.begin(), radii.end(), r->radius) == radii.end()) radii.push_back(r->radius);
    }
    auto find = [&](LayoutKind l, uint32_t radius) -> const CoherenceRow* {
      for (const CoherenceRow* r : group)
        if (r->layout == l && r->radius == radius) return r;
      return nullptr;
    };
    auto table = [&](const std::string& title, auto value) {
      std::printf("\n%s, dims %ux%ux%u\n%8s", title.c_str(), std::get<0>(dims), std::get<1>(dims),
                  std::get<2>(dims), "radius");
      for (LayoutKind l : layouts) std::printf(" %12s", layout_name(l));
      std::printf("\n");
      for (uint32_t radius : radii) {
        std::printf("%8u", radius);
        for (LayoutKind l : layouts) {
          const CoherenceRow* r = find(l, radius);
          std::printf(" %12.2f", r ? value(*r) : 0.0);
        }
        std::printf("\n");
      }
    };
    table("mean |offset difference| to neighbours within the radius (voxels)",
          [](const CoherenceRow& r) { return r.mean_abs_offset_difference; });
    for (size_t vi = 0; vi < o.voxel_bytes.size(); ++vi)
      table("distinct " + std::to_string(o.line_bytes) + "-byte lines per neighbourhood, " +
                std::to_string(o.voxel_bytes[vi]) + "-byte voxels",
            [vi](const CoherenceRow& r) { return r.mean_lines[vi]; });
  }
}

void print_flags(const nlohmann::json* flags, const char* indent, const char* suffix) {
  if (!flags || !flags->is_array()) return;
  for (const auto& f : *flags)
    if (f.is_string()) std::printf("%sflagged: %s%s\n", indent, f.get<std::string>().c_str(), suffix);
}

void print_level_flags(const nlohmann::json& miss_costs, const char* indent) {
  const nlohmann::json* levels = json_at(miss_costs, {"levels"});
  if (!levels || !levels->is_array()) return;
  for (const auto& l : *levels) print_flags(json_at(l, {"flags"}), indent);
}

}  // namespace raycurve::cli
