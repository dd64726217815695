// Shared pieces of the subcommands: registration, strict parsing of option values (each error names the
// option and says what was expected, as a UsageError: exit status 2), and terminal progress.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json_fwd.hpp>

#include "raycurve/coherence.hpp"
#include "raycurve/error.hpp"
#include "raycurve/layout.hpp"

namespace raycurve::cli {

// --help as CLI11 lays it out, each description wrapped to the terminal's width (help_width()): an
// option's under its right column, a subcommand's description and footer as paragraphs.
class HelpFormatter : public CLI::Formatter {
 public:
  explicit HelpFormatter(size_t width) : width_(width) { column_width(30); }
  std::string make_option(const CLI::Option* opt, bool is_positional) const override;
  std::string make_subcommand(const CLI::App* sub) const override;
  std::string make_description(const CLI::App* app) const override;
  std::string make_footer(const CLI::App* app) const override;

 private:
  size_t width_;
  std::string two_columns(const std::string& left, const std::string& text) const;
};
// The width help is wrapped to: $COLUMNS where set (60..200), else the terminal's, else 100.
size_t help_width();
// `text` wrapped at `width` columns, its first line starting at column `first` and the others indented
// to `indent`. A line break is kept before an indented line, after one ending in ':' and around an empty
// line; other breaks are joined, so that text written with breaks reflows.
std::string wrap_text(const std::string& text, size_t width, size_t indent, size_t first);

// What a subcommand does once the whole command line parsed; returns the exit status.
using Action = std::function<int()>;

void add_run(CLI::App& app, Action& action);
void add_curve(CLI::App& app, Action& action);
void add_coherence(CLI::App& app, Action& action);
void add_simulate(CLI::App& app, Action& action);
void add_probe(CLI::App& app, Action& action);
void add_render(CLI::App& app, Action& action);
void add_compare(CLI::App& app, Action& action);     // compare and merge
void add_crosscheck(CLI::App& app, Action& action);  // and its child, crosscheck-render (hidden)
void add_summary(CLI::App& app, Action& action);     // summary and export

// What run prints when it finishes, from the report it wrote (summary.cpp): a run's, a merged or pooled
// one, or a thesis sweep's. At most a screen unless `verbose`.
void print_report_summary(const nlohmann::json& report, const std::string& path, bool verbose);
// A cross-check report's table and rankings, as crosscheck prints them (crosscheck.cpp).
void print_crosscheck_summary(const nlohmann::json& report);
// Every subcommand above, in the order --help lists them.
void add_all(CLI::App& app, Action& action);

// An older name of an option, still accepted: it sets `value` as `current` does, and --help lists
// `current` alone. Returns the hidden option.
CLI::Option* add_old_name(CLI::App* sub, const std::string& old_name, std::string& value,
                          const std::string& current);

// The help of run's and summary's --verbose.
inline constexpr const char* kVerboseHelp =
    "Print the whole summary: each pass's drift, each flagged fit's numbers, the cost model at each volume "
    "size and at the floors, what each thesis claim measured";

// The help of run's and probe's --fixed-addresses.
inline constexpr const char* kFixedAddressesHelp =
    "Run with address randomization off (ADDR_NO_RANDOMIZE, the program started again), so that code, "
    "tables and volumes sit at the same addresses in every run: where things happen to sit then no "
    "longer changes measured L1 misses from run to run (it has changed them several times over); "
    "another tenant of the same core still can";

// "X,Y,Z" with each axis 1 .. 2^21.
Dims parse_dims(const std::string& text, const std::string& option);
// "X,Y,Z" with each coordinate 0 .. max.
Coord3 parse_coord3(const std::string& text, const std::string& option, uint32_t max);
// A decimal integer in [min, max]; no sign, spaces, fraction or trailing characters.
uint64_t parse_uint(const std::string& text, const std::string& option, uint64_t min, uint64_t max);
// A finite decimal number in [lo, hi]; NaN, infinities and garbage exit 2 naming the option.
float parse_float(const std::string& text, const std::string& option, float lo, float hi);
// "a,b,c" of parse_float values.
std::vector<float> parse_float_list(const std::string& text, const std::string& option, float lo, float hi);
// "a,b,c" of parse_uint values.
std::vector<uint32_t> parse_uint_list(const std::string& text, const std::string& option, uint32_t min,
                                      uint32_t max);
std::vector<LayoutKind> parse_layouts(const std::string& text, const std::string& option);
// "a,b,c", each part parsed by `parse`; a part it refuses is a UsageError naming the option and `expected`.
template <class T>
std::vector<T> parse_list(const std::string& text, const std::string& option,
                          bool (*parse)(const std::string&, T&), const std::string& expected) {
  std::vector<T> out;
  size_t start = 0;
  while (true) {
    const size_t end = text.find(',', start);
    const std::string part = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    T v;
    if (!parse(part, v))
      throw UsageError(option + ": unknown value '" + part + "' (expected " + expected + ")");
    out.push_back(v);
    if (end == std::string::npos) return out;
    start = end + 1;
  }
}
// --image's "W,H", each side 1 .. max pixels, into *width and *height.
void parse_image(const std::string& text, uint32_t max, int* width, int* height);
// A built-in scene's name: brain, engine or vessels.
bool parse_scene(const std::string& s, std::string& out);
// "4M,8M,64M": sizes as a cache spec writes them (K, M, G suffixes), each from 1 up.
std::vector<uint64_t> parse_size_list(const std::string& text, const std::string& option);

// Each string of a list of flags (none where `flags` is null or not a list), a line each as
// "<indent>flagged: <flag><suffix>".
void print_flags(const nlohmann::json* flags, const char* indent = "", const char* suffix = "");
// Every flag of each level of a report's context.miss_costs (not_positive, not_held), by print_flags:
// run's summary and pool's print them alike.
void print_level_flags(const nlohmann::json& miss_costs, const char* indent = "");

// SIGINT, SIGTERM and SIGHUP (Ctrl-C, Slurm, timeout, systemd, a closed terminal) while one is alive:
// the first sets requested() and signal(), so that the work stops after the step under way and its
// finished part is written; a second ends the process at once by that signal, leaving any report as it
// was (reports are written atomically). The previous handlers come back when it goes.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  const std::atomic<bool>* requested() const;
  int signal() const;  // the first signal's number, 0 while none came
  // 128 + the signal where one came (the shell's status of a process it ended), else `status`.
  int exit_status(int status) const { return signal() ? 128 + signal() : status; }
};

// Progress on stderr: on a terminal one line redrawn in place, "label: i/n, elapsed, estimate", or for a
// stage "label: i/n, elapsed what". Off a terminal silent, unless `log_every` is 0 or more: then the
// same as whole lines, at the first step, at each new stage, at the end, and otherwise at most every
// `log_every` seconds (0: every step), so that a batch system's log shows how far a long run is. `quiet`
// silences both.
class Progress {
 public:
  static constexpr double kLogSeconds = 10;  // run's default
  explicit Progress(std::string label, double log_every = -1, bool quiet = false);
  // `what`: the step under way, where steps differ (probe's stages).
  void update(size_t done, size_t total, const std::string& what = "");
  // As update(), the time left paced by `fraction` (0..1) of the work done rather than by the steps,
  // where steps differ in cost and the caller can tell by how much (a render's tiles).
  void update(size_t done, size_t total, double fraction);
  void finish();

 private:
  std::string label_;
  bool terminal_, enabled_;  // stderr is a terminal; anything is drawn at all
  double log_every_;
  double start_;
  double drawn_at_ = 0;  // when the last line was drawn
  double first_at_ = 0;  // when the first was, and at which step: the estimate's pace is since then
  size_t first_done_ = 0;
  size_t logged_done_ = size_t(-1);  // off a terminal: the step last logged
  double first_fraction_ = 0;
  std::string what_;
  bool drawn_ = false;
  void draw(size_t done, size_t total, const std::string& what, double fraction);
};

// The coherence results as readable tables (one per measure), for the terminal.
void print_coherence_tables(const std::vector<CoherenceRow>& rows, const CoherenceOptions& options);

}  // namespace raycurve::cli
