#include "raycurve/analysis.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "raycurve/error.hpp"
#include "raycurve/latency.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/volume_io.hpp"

namespace raycurve {

namespace {

// Keeps every access of a traced render, to replay it into differently sampled hierarchies.
class Recorder final : public sim::AccessSink {
 public:
  void access(uint64_t address, uint32_t size, bool write) override {
    (void)write;
    addresses.push_back(address);
    sizes.push_back(size);
  }
  std::vector<uint64_t> addresses;
  std::vector<uint32_t> sizes;
};

// The recorded reads as the renderer hands them to a simulator (through sim::ReadBatch): in batches of
// up to 256 of one size.
void replay_batches(sim::AccessSink& sink, const Recorder& trace) {
  const size_t n = trace.addresses.size();
  for (size_t i = 0, j; i < n; i = j) {
    for (j = i + 1; j < n && j - i < 256 && trace.sizes[j] == trace.sizes[i];) ++j;
    sink.reads(&trace.addresses[i], j - i, trace.sizes[i]);
  }
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

double image_rmse(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.rgba.size() != b.rgba.size())
    throw InputError("image_rmse: images of different sizes (" + std::to_string(a.width) + "x" +
                     std::to_string(a.height) + " and " + std::to_string(b.width) + "x" +
                     std::to_string(b.height) + ")");
  if (a.rgba.empty()) return 0.0;
  double sum = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i) {
    const double d = (double(a.rgba[i]) - double(b.rgba[i])) / 255.0;
    sum += d * d;
  }
  return std::sqrt(sum / double(a.rgba.size()));
}

namespace {

// The set sampling rows: the trilinear render's trace simulated in full and at each fraction of the sets
// (each timed as the median of 3), their misses and relative errors against the full simulation, and
// each fraction's speed-up over it.
nlohmann::json sampling_rows(const SpeedVsErrorOptions& o, const Volume<float, ScanlineLayout>& vol,
                             const RenderOptions& base, const TransferFunction& tf) {
  nlohmann::json simulator = nlohmann::json::array();
  if (o.levels.empty()) return simulator;
  Recorder trace;
  RenderOptions ro = base;
  ro.filter = Filter::trilinear;
  ro.step = 1.0f;
  render_volume(vol, ro, tf, trace_into(&trace));
  std::vector<uint64_t> full;
  for (uint32_t every : o.sample_every) {
    sim::HierarchyOptions ho;
    ho.classify_misses = false;
    ho.sample_every = every;
    std::vector<double> times;
    std::vector<uint64_t> misses;
    sim::Hierarchy h(o.levels, ho);  // built once: a large level costs more to build than to clear
    for (int r = 0; r < 3; ++r) {
      if (r > 0) h.reset();
      const auto t0 = std::chrono::steady_clock::now();
      replay_batches(h, trace);
      times.push_back(seconds_since(t0));
      misses.clear();
      for (size_t l = 0; l < h.level_count(); ++l) misses.push_back(h.stats(l).misses);
    }
    if (every == 1 || full.empty()) full = misses;
    nlohmann::json errors = nlohmann::json::object(), m = nlohmann::json::object();
    for (size_t l = 0; l < misses.size(); ++l) {
      m[o.levels[l].name] = misses[l];
      errors[o.levels[l].name] =
          full[l] ? std::abs(double(misses[l]) - double(full[l])) / double(full[l]) : 0.0;
    }
    simulator.push_back({{"sample_every", every},
                         {"fraction", 1.0 / every},
                         {"seconds", median(times)},
                         {"accesses", trace.addresses.size()},
                         {"misses", m},
                         {"relative_error", errors}});
  }
  const double full_s = simulator.empty() ? 0.0 : simulator[0]["seconds"].get<double>();
  for (auto& s : simulator)
    s["speedup"] = s["seconds"].get<double>() > 0 ? full_s / s["seconds"].get<double>() : 0.0;
  return simulator;
}

// The renderer's rows: each filter at each step, timed as the median of 3, with its image's RMSE
// against the tricubic reference at step 0.25.
nlohmann::json step_rows(const SpeedVsErrorOptions& o, const Volume<float, ScanlineLayout>& vol,
                         const RenderOptions& base, const TransferFunction& tf) {
  RenderOptions ref_opts = base;
  ref_opts.filter = Filter::tricubic;
  ref_opts.step = 0.25f;
  const RenderResult reference = render_volume(vol, ref_opts, tf);
  nlohmann::json renderer = nlohmann::json::array();
  for (Filter f : o.filters)
    for (float step : o.steps) {
      RenderOptions ro = base;
      ro.filter = f;
      ro.step = step;
      std::vector<double> times;
      RenderResult r;
      for (int k = 0; k < 3; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        r = render_volume(vol, ro, tf);
        times.push_back(seconds_since(t0));
      }
      renderer.push_back({{"filter", filter_name(f)},
                          {"step", step},
                          {"seconds", median(times)},
                          {"samples", r.stats.samples},
                          {"rmse", image_rmse(r.image, reference.image)}});
    }
  return renderer;
}

}  // namespace

nlohmann::json speed_vs_error(const SpeedVsErrorOptions& o) {
  const ScalarField field = load_scene_or_volume(o.scene);
  const TransferFunction tf = TransferFunction::for_scene(o.scene);
  const Volume<float, ScanlineLayout> vol(field, ScanlineLayout(field.dims));
  RenderOptions base;
  base.gradient = GradientMode::central;
  base.camera = o.camera;
  base.width = o.width;
  base.height = o.height;
  base.threads = 1;
  const nlohmann::json simulator = sampling_rows(o, vol, base, tf);
  const nlohmann::json renderer = step_rows(o, vol, base, tf);
  return {{"simulator",
           {{"scene", o.scene},
            {"layout", "scanline"},
            {"filter", "trilinear"},
            {"camera", o.camera},
            {"rows", simulator}}},
          {"renderer",
           {{"scene", o.scene},
            {"layout", "scanline"},
            {"camera", o.camera},
            {"image", {o.width, o.height}},
            {"reference", {{"filter", "tricubic"}, {"step", 0.25}}},
            {"rows", renderer}}}};
}

LeastSquaresFit least_squares_fit(const std::vector<std::vector<double>>& x, const std::vector<double>& y) {
  const size_t n = x.size(), k = n ? x[0].size() : 0;
  if (n < k || k == 0) return {};
  // Normal equations on columns scaled to unit norm, solved with partial pivoting.
  std::vector<double> scale(k, 0.0);
  for (const auto& row : x)
    for (size_t j = 0; j < k; ++j) scale[j] += row[j] * row[j];
  for (double& s : scale) s = s > 0 ? std::sqrt(s) : 0.0;
  for (double s : scale)
    if (s == 0) return {};
  // Gauss-Jordan on [M | X^T y | I], M the scaled X^T X: the right-hand columns end as M^-1.
  std::vector<std::vector<double>> a(k, std::vector<double>(2 * k + 1, 0.0));
  for (size_t r = 0; r < n; ++r)
    for (size_t i = 0; i < k; ++i) {
      for (size_t j = 0; j < k; ++j) a[i][j] += x[r][i] / scale[i] * x[r][j] / scale[j];
      a[i][k] += x[r][i] / scale[i] * y[r];
    }
  for (size_t i = 0; i < k; ++i) a[i][k + 1 + i] = 1.0;
  for (size_t c = 0; c < k; ++c) {
    size_t p = c;
    for (size_t r = c + 1; r < k; ++r)
      if (std::abs(a[r][c]) > std::abs(a[p][c])) p = r;
    if (std::abs(a[p][c]) < 1e-12) return {};
    std::swap(a[c], a[p]);
    for (size_t r = 0; r < k; ++r) {
      if (r == c) continue;
      const double f = a[r][c] / a[c][c];
      for (size_t j = c; j <= 2 * k; ++j) a[r][j] -= f * a[c][j];
    }
  }
  LeastSquaresFit fit;
  fit.b.resize(k);
  fit.inverse_diagonal.resize(k);
  for (size_t i = 0; i < k; ++i) {
    fit.b[i] = a[i][k] / a[i][i] / scale[i];
    // (X^T X)^-1 = S^-1 M^-1 S^-1 for the column scales S.
    fit.inverse_diagonal[i] = a[i][k + 1 + i] / a[i][i] / (scale[i] * scale[i]);
  }
  return fit;
}

namespace {

// One layout's entry of a cost model's fit: its fitted time per sample and, over its results, the
// shares of their total time that the samples (addressing and arithmetic) and the misses take.
nlohmann::json layout_entry(double seconds_per_sample, double addressing_s, double memory_s, double total_s) {
  return {{"ns_per_sample", seconds_per_sample * 1e9},
          {"addressing_share", total_s > 0 ? addressing_s / total_s : 0.0},
          {"memory_share", total_s > 0 ? memory_s / total_s : 0.0}};
}

// How much L1 and L2 misses move together once each layout's samples are accounted for: the correlation
// of their residuals after each layout's samples are fitted away (through the origin, as the model
// has no intercept). Near +-1 the regression cannot split their costs.
struct FitObs {  // one result as the fitted model sees it
  std::string layout;
  double time, samples, l1, l2;
};

double partial_correlation(const std::vector<FitObs>& obs) {
  std::map<std::string, std::array<double, 3>> sums;  // sum S^2, sum S*L1, sum S*L2 per layout
  for (const FitObs& o : obs) {
    auto& s = sums[o.layout];
    s[0] += o.samples * o.samples;
    s[1] += o.samples * o.l1;
    s[2] += o.samples * o.l2;
  }
  double xy = 0, xx = 0, yy = 0;
  for (const FitObs& o : obs) {
    const auto& s = sums[o.layout];
    if (s[0] <= 0) continue;
    const double r1 = o.l1 - s[1] / s[0] * o.samples, r2 = o.l2 - s[2] / s[0] * o.samples;
    xy += r1 * r2;
    xx += r1 * r1;
    yy += r2 * r2;
  }
  return xx > 0 && yy > 0 ? xy / std::sqrt(xx * yy) : 0.0;
}

// A result as the bounded fit reads it: its layout, time, samples and each level's simulated misses.
struct BoundedObs {
  std::string layout;
  double time, samples;
  std::vector<double> misses;
};

// The results with every level's misses, by filter.
std::map<std::string, std::vector<BoundedObs>> bounded_observations(
    const nlohmann::json& results, const std::vector<std::pair<std::string, double>>& lo) {
  const size_t m = lo.size();
  std::map<std::string, std::vector<BoundedObs>> by_filter;
  for (const auto& r : results) {
    const nlohmann::json *filter = json_at(r, {"filter"}), *layout = json_at(r, {"layout"});
    const nlohmann::json *time = json_number(r, {"time", "median_s"}), *samples = json_number(r, {"samples"});
    if (!filter || !filter->is_string() || !layout || !layout->is_string() || !time || !samples) continue;
    BoundedObs o{layout->get<std::string>(), time->get<double>(), samples->get<double>(), {}};
    for (const auto& [level, c] : lo)
      if (const nlohmann::json* n = json_number(r, {"simulated", "lru", level.c_str(), "misses"}))
        o.misses.push_back(n->get<double>());
    if (o.misses.size() == m) by_filter[filter->get<std::string>()].push_back(o);
  }
  return by_filter;
}

// The best bounded fit of one filter's results: each level's cost free, at its floor or at its
// dependent cost (state 0, 1, 2), tried in every combination; the best whose free costs land within
// their bounds. Also the residuals with every cost at its floor and at its dependent cost.
struct BoundedFit {
  double ss = std::numeric_limits<double>::infinity();
  double ss_floors = std::numeric_limits<double>::quiet_NaN(), ss_dependent = ss_floors;
  std::vector<double> a, c;  // ns per sample by layout (seconds), ns per miss by level
  std::vector<int> state;
};

BoundedFit best_bounded_fit(const std::vector<BoundedObs>& obs, const std::vector<std::string>& layouts,
                            const std::vector<std::pair<std::string, double>>& lo,
                            const std::vector<std::pair<std::string, double>>& hi) {
  const size_t m = lo.size();
  const auto layout_of = [&](const BoundedObs& o) {
    return size_t(std::find(layouts.begin(), layouts.end(), o.layout) - layouts.begin());
  };
  BoundedFit best;
  // state[i]: 0 free, 1 at the floor, 2 at the dependent cost.
  std::vector<int> state(m, 0);
  for (;;) {
    std::vector<size_t> free;
    for (size_t i = 0; i < m; ++i)
      if (state[i] == 0) free.push_back(i);
    const size_t k = layouts.size() + free.size();
    if (obs.size() > k) {
      std::vector<std::vector<double>> x;
      std::vector<double> y;
      for (const BoundedObs& o : obs) {
        std::vector<double> row(k, 0.0);
        row[layout_of(o)] = o.samples;
        double fixed = 0;
        for (size_t i = 0; i < m; ++i)
          if (state[i] != 0) fixed += (state[i] == 1 ? lo[i].second : hi[i].second) * 1e-9 * o.misses[i];
        for (size_t f = 0; f < free.size(); ++f) row[layouts.size() + f] = o.misses[free[f]];
        x.push_back(row);
        y.push_back(o.time - fixed);
      }
      const LeastSquaresFit fit = least_squares_fit(x, y);
      if (!fit.b.empty()) {
        std::vector<double> c(m);
        bool inside = true;
        for (size_t i = 0; i < m; ++i) {
          const double a = std::min(lo[i].second, hi[i].second), b = std::max(lo[i].second, hi[i].second);
          if (state[i] == 1) c[i] = lo[i].second;
          if (state[i] == 2) c[i] = hi[i].second;
          if (state[i] == 0) {
            c[i] =
                fit.b[layouts.size() + size_t(std::find(free.begin(), free.end(), i) - free.begin())] * 1e9;
            inside = inside && c[i] >= a * (1 - 1e-9) && c[i] <= b * (1 + 1e-9);
          }
        }
        double ss = 0;
        for (size_t r = 0; r < x.size(); ++r) {
          double pred = 0;
          for (size_t j = 0; j < k; ++j) pred += fit.b[j] * x[r][j];
          ss += (y[r] - pred) * (y[r] - pred);
        }
        if (std::all_of(state.begin(), state.end(), [](int v) { return v == 1; })) best.ss_floors = ss;
        if (std::all_of(state.begin(), state.end(), [](int v) { return v == 2; })) best.ss_dependent = ss;
        if (inside && ss < best.ss) {
          best.ss = ss;
          best.a.assign(fit.b.begin(), fit.b.begin() + std::ptrdiff_t(layouts.size()));
          best.c = c;
          best.state = state;
        }
      }
    }
    size_t i = 0;  // the next assignment, counting in base 3
    while (i < m && state[i] == 2) state[i++] = 0;
    if (i == m) break;
    ++state[i];
  }
  return best;
}

// One filter's bounded fit as the report holds it: its costs, where each lies in its bracket, each
// layout's shares, R^2 and its flags; or why there is none.
nlohmann::json bounded_fit_json(const std::string& filter, const std::vector<BoundedObs>& obs,
                                const std::vector<std::string>& layouts,
                                const std::vector<std::pair<std::string, double>>& lo,
                                const BoundedFit& best) {
  const size_t m = lo.size();
  const auto layout_of = [&](const BoundedObs& o) {
    return size_t(std::find(layouts.begin(), layouts.end(), o.layout) - layouts.begin());
  };
  nlohmann::json f = {{"filter", filter}, {"observations", obs.size()}};
  if (best.c.empty()) {
    f["reason"] = "no fit: too few results for the coefficients, or the columns are collinear";
    return f;
  }
  double mean = 0, ss_tot = 0;
  for (const BoundedObs& o : obs) mean += o.time / double(obs.size());
  for (const BoundedObs& o : obs) ss_tot += (o.time - mean) * (o.time - mean);
  nlohmann::json ns = nlohmann::json::object(), at = nlohmann::json::object();
  for (size_t i = 0; i < m; ++i) {
    ns[lo[i].first] = best.c[i];
    at[lo[i].first] = best.state[i] == 1 ? "floor" : best.state[i] == 2 ? "dependent" : "between";
  }
  std::map<std::string, std::array<double, 3>> share;  // layout -> addressing, memory, total
  for (const BoundedObs& o : obs) {
    auto& sh = share[o.layout];
    sh[0] += best.a[layout_of(o)] * o.samples;
    for (size_t i = 0; i < m; ++i) sh[1] += best.c[i] * 1e-9 * o.misses[i];
    sh[2] += o.time;
  }
  nlohmann::json per_layout = nlohmann::json::object(), flags = nlohmann::json::array();
  for (size_t j = 0; j < layouts.size(); ++j) {
    const auto& sh = share[layouts[j]];
    per_layout[layouts[j]] = layout_entry(best.a[j], sh[0], sh[1], sh[2]);
    if (best.a[j] < 0) flags.push_back("negative ns_per_sample of " + layouts[j]);
  }
  const auto r2 = [&](double ss) { return ss_tot > 0 ? 1.0 - ss / ss_tot : 1.0; };
  f["r2"] = r2(best.ss);
  // How far the results tell the bracket's ends apart: where both ends fit within the noise of the
  // best (their extra squared residual under 3.84 times the residual variance, a 95% chi-square bound
  // for one coefficient), the costs found are hardly determined.
  if (std::isfinite(best.ss_floors) && std::isfinite(best.ss_dependent)) {
    f["r2_at_floors"] = r2(best.ss_floors);
    f["r2_at_dependent"] = r2(best.ss_dependent);
    const size_t coefficients = layouts.size() + m;
    const double variance = obs.size() > coefficients ? best.ss / double(obs.size() - coefficients) : 0.0;
    if (std::max(best.ss_floors, best.ss_dependent) - best.ss <= 3.84 * variance) {
      char text[240];
      std::snprintf(text, sizeof text,
                    "weakly determined: R^2 %.3f here, %.3f with every miss at its floor and %.3f at its "
                    "dependent cost, within the results' noise of each other: they hardly say where in "
                    "the bracket the costs lie",
                    r2(best.ss), r2(best.ss_floors), r2(best.ss_dependent));
      flags.push_back(text);
    }
  }
  f["ns_per_miss"] = ns;
  f["at"] = at;
  f["layouts"] = per_layout;
  f["flags"] = flags;
  return f;
}

// Between the two pricings: per filter, each level's cost of a miss fitted together with each layout's
// cost of a sample, every miss cost held within [floor, dependent] as the chases measured them (a
// least-squares fit with bounds: the best of the fits with each level free, at its floor or at its
// dependent cost, whose free costs land within their bounds; exact, as the problem is convex and has
// few levels).
nlohmann::json bounded_model(const nlohmann::json& results,
                             const std::vector<std::pair<std::string, double>>& lo,
                             const std::vector<std::pair<std::string, double>>& hi) {
  nlohmann::json out = {
      {"model",
       "time_s = a[layout]*samples + sum over levels of c[level]*1e-9*misses[level] (simulated lru), a and "
       "c fitted per filter with each c within [floor, dependent] of context.miss_costs"},
      {"memory_share_is", "what the results call for within the chases' bracket"}};
  const size_t m = lo.size();
  const auto same_level = [](const auto& a, const auto& b) { return a.first == b.first; };
  if (m != hi.size() || m == 0 || m > 6 || !std::equal(lo.begin(), lo.end(), hi.begin(), same_level)) {
    out["reason"] = "the floors and the dependent costs do not name the same levels";
    out["fits"] = nlohmann::json::array();
    return out;
  }
  nlohmann::json fits = nlohmann::json::array();
  for (const auto& [filter, obs] : bounded_observations(results, lo)) {
    std::vector<std::string> layouts;
    for (const BoundedObs& o : obs)
      if (std::find(layouts.begin(), layouts.end(), o.layout) == layouts.end()) layouts.push_back(o.layout);
    fits.push_back(bounded_fit_json(filter, obs, layouts, lo, best_bounded_fit(obs, layouts, lo, hi)));
  }
  out["fits"] = fits;
  return out;
}

// A result as the calibrated fits read it: its layout, time, samples and its misses' time at the prices.
struct CalibratedObs {
  std::string layout;
  double time, samples, memory;
};

// One filter's calibrated fit: each layout's cost of a sample fitted to what remains of its time.
nlohmann::json calibrated_fit(const std::string& filter, const std::vector<CalibratedObs>& obs) {
  struct Sums {
    double ss = 0, s = 0, st = 0, m = 0, t = 0, a = 0;  // S^2, S, S*(t - m), m, t; the fitted a
  };
  std::map<std::string, Sums> per;
  for (const CalibratedObs& o : obs) {
    Sums& p = per[o.layout];
    p.ss += o.samples * o.samples;
    p.s += o.samples;
    p.st += o.samples * (o.time - o.memory);
    p.m += o.memory;
    p.t += o.time;
  }
  for (auto& [layout, p] : per) p.a = p.ss > 0 ? p.st / p.ss : 0.0;
  double mean = 0, ss_tot = 0, ss_res = 0;
  for (const CalibratedObs& o : obs) mean += o.time / double(obs.size());
  for (const CalibratedObs& o : obs) {
    const double pred = per[o.layout].a * o.samples + o.memory;
    ss_res += (o.time - pred) * (o.time - pred);
    ss_tot += (o.time - mean) * (o.time - mean);
  }
  nlohmann::json layouts = nlohmann::json::object(), flags = nlohmann::json::array();
  for (const auto& [layout, p] : per) {
    layouts[layout] = layout_entry(p.a, p.a * p.s, p.m, p.t);
    if (p.a < 0)
      flags.push_back("negative ns_per_sample of " + layout +
                      ": its misses at the chased latencies take longer than it ran");
  }
  return {{"filter", filter},
          {"observations", obs.size()},
          {"r2", ss_tot > 0 ? 1.0 - ss_res / ss_tot : 1.0},
          {"layouts", layouts},
          {"flags", flags}};
}

// The calibrated fits with the levels priced at `costs` and the last level at its one cost, or
// (by_size) at each result's volume's from `by_data`; `priced_by_data` counts the results so priced.
nlohmann::json calibrated_fits(const nlohmann::json& results,
                               const std::vector<std::pair<std::string, double>>& costs,
                               const std::map<uint64_t, double>& by_data, bool by_size,
                               size_t& priced_by_data) {
  priced_by_data = 0;
  std::map<std::string, std::vector<CalibratedObs>> by_filter;
  for (const auto& r : results) {
    const nlohmann::json *filter = json_at(r, {"filter"}), *layout = json_at(r, {"layout"});
    const nlohmann::json *time = json_number(r, {"time", "median_s"}), *samples = json_number(r, {"samples"});
    if (!filter || !filter->is_string() || !layout || !layout->is_string() || !time || !samples) continue;
    double memory = 0;
    bool complete = true;
    const nlohmann::json* volume = json_number(r, {"volume_memory", "bytes"});
    const auto own = by_size && volume && volume->is_number_unsigned() ? by_data.find(volume->get<uint64_t>())
                                                                       : by_data.end();
    for (size_t k = 0; k < costs.size(); ++k) {
      const auto& [level, c] = costs[k];
      const nlohmann::json* m = json_number(r, {"simulated", "lru", level.c_str(), "misses"});
      if (!m) {
        complete = false;
        break;
      }
      const bool last = k + 1 == costs.size() && own != by_data.end();
      memory += (last ? own->second : c) * 1e-9 * m->get<double>();
    }
    if (complete && own != by_data.end()) ++priced_by_data;
    if (complete)
      by_filter[filter->get<std::string>()].push_back(
          {layout->get<std::string>(), time->get<double>(), samples->get<double>(), memory});
  }
  nlohmann::json fits = nlohmann::json::array();
  for (const auto& [filter, obs] : by_filter) fits.push_back(calibrated_fit(filter, obs));
  return fits;
}

// The levels that did not hold their own chase (latency.hpp, flag_level_costs): their costs and the level
// above's are that run's memory, not the hierarchy's.
nlohmann::json levels_not_held(const nlohmann::json& miss_costs) {
  nlohmann::json not_held = nlohmann::json::array();
  for (const nlohmann::json& l : miss_costs["levels"])
    if (const nlohmann::json* flags = json_at(l, {"flags"}); flags && flags->is_array())
      for (const auto& f : *flags)
        if (f.is_string() && f.get<std::string>().starts_with("not_held") && l.contains("level") &&
            l["level"].is_string()) {
          not_held.push_back(l["level"]);
          break;
        }
  return not_held;
}

// The fits with the last level's misses as chased past it at each result's volume size.
nlohmann::json by_volume_size_model(const nlohmann::json& results, const nlohmann::json& miss_costs,
                                    const std::vector<std::pair<std::string, double>>& costs,
                                    const std::map<uint64_t, double>& by_data) {
  size_t priced = 0;
  nlohmann::json last_by_data = nlohmann::json::object();
  for (const auto& [bytes, c] : by_data) last_by_data[std::to_string(bytes)] = c;
  // The volume sizes whose pause test lost lines in time: their one-chain prices are the chase's pace.
  nlohmann::json lost = nlohmann::json::array();
  if (const nlohmann::json* list = json_at(miss_costs, {"last_level_by_data"}); list && list->is_array())
    for (const auto& d : *list) {
      const nlohmann::json* bytes = json_number(d, {"data_bytes"});
      const nlohmann::json* flag = json_at(d, {"paused", "lost_in_time"});
      if (bytes && bytes->is_number_unsigned() && flag && flag->is_boolean() && flag->get<bool>())
        lost.push_back(bytes->get<uint64_t>());
    }
  // Where every volume is under 4x the last level, each size's chase is the one past it (latency.cpp's
  // chase_sizes), so these fits are the first ones again: said, so that readers need not compare them.
  bool same = true;
  for (const auto& [bytes, c] : by_data) same = same && c == costs.back().second;
  nlohmann::json fits = calibrated_fits(results, costs, by_data, true, priced);
  return {{"last_level_ns_per_miss_by_data_bytes", last_by_data},
          {"fits", fits},
          {"priced_by_volume_size", priced},
          {"lost_in_time_data_bytes", lost},
          {"same_as_fits", same}};
}

// The same misses priced at the floor of overlapped chases: the memory share as small as overlap alone
// can make it, so that it and the calibrated fits bracket the time the misses take.
nlohmann::json overlapped_model(const nlohmann::json& results, const nlohmann::json& miss_costs,
                                const std::vector<std::pair<std::string, double>>& floor) {
  size_t unused = 0;
  nlohmann::json overlapped = {
      {"memory_share_is",
       "at least, but for prefetching: each miss at the floor of independent chases, as many in flight as "
       "helped"}};
  if (floor.empty()) {
    overlapped["reason"] = miss_costs.is_object() && miss_costs.contains("levels") &&
                                   miss_costs["levels"].is_array() && !miss_costs["levels"].empty() &&
                                   miss_costs["levels"][0].is_object() &&
                                   !miss_costs["levels"][0].contains("overlapped_ns_per_miss")
                               ? "no overlapped chases in the report (made before they were taken)"
                               : "the overlapped miss costs are not all positive numbers";
  } else {
    nlohmann::json fns = nlohmann::json::object();
    for (const auto& [level, c] : floor) fns[level] = c;
    overlapped["ns_per_miss"] = fns;
    overlapped["fits"] = calibrated_fits(results, floor, {}, false, unused);
  }
  return overlapped;
}

// The calibrated model: each level's misses priced at their chased latency, each layout's cost of a
// sample fitted to what remains of the time.
nlohmann::json calibrated_model(const nlohmann::json& results, const nlohmann::json& miss_costs) {
  const std::vector<std::pair<std::string, double>> costs = miss_costs_ns(miss_costs);
  nlohmann::json out = {
      {"model",
       "time_s = a[layout]*samples + sum over levels of ns_per_miss[level]*1e-9*misses[level] "
       "(simulated lru), ns_per_miss from the pointer chases of context.miss_costs, per filter; "
       "by_volume_size: the same with the last level's misses at the chase past it at each result's "
       "volume size"},
      {"memory_share_is",
       "at most: the chases' latencies, as if no miss overlapped another (the renderer "
       "overlaps independent misses)"}};
  if (costs.empty()) {
    out["reason"] =
        miss_costs.is_object() && miss_costs.contains("reason") && miss_costs["reason"].is_string()
            ? "no miss costs: " + miss_costs["reason"].get<std::string>()
        : miss_costs.is_null() ? std::string("no miss costs in the report (made before they were measured)")
                               : std::string("the miss costs are not all positive numbers");
    return out;
  }
  nlohmann::json ns = nlohmann::json::object();
  for (const auto& [level, c] : costs) ns[level] = c;
  out["ns_per_miss"] = ns;
  out["levels_not_held"] = levels_not_held(miss_costs);
  // The last level's misses as chased past it at each result's volume size, an alternative pricing
  // fitted beside the first where those chases were taken.
  const std::map<uint64_t, double> by_data = last_level_costs_by_data(miss_costs);
  size_t unused = 0;
  out["fits"] = calibrated_fits(results, costs, by_data, false, unused);
  if (!by_data.empty()) out["by_volume_size"] = by_volume_size_model(results, miss_costs, costs, by_data);
  const std::vector<std::pair<std::string, double>> floor =
      miss_costs_ns(miss_costs, "overlapped_ns_per_miss");
  out["overlapped"] = overlapped_model(results, miss_costs, floor);
  if (!floor.empty()) out["bounded"] = bounded_model(results, floor, costs);
  return out;
}

// The results the free fit reads, by filter: measured L1 fills and L2 demand misses where the result
// has both (then `source` is "measured"), otherwise its simulated lru misses. A result without what the
// model needs (it could not be simulated, or a report from elsewhere lacks a field) is left out.
std::map<std::string, std::vector<FitObs>> fit_observations(const nlohmann::json& results,
                                                            std::string& source) {
  std::map<std::string, std::vector<FitObs>> by_filter;
  source = "simulated lru";
  for (const auto& r : results) {
    const nlohmann::json* l1_sim = json_number(r, {"simulated", "lru", "L1", "misses"});
    const nlohmann::json *filter = json_at(r, {"filter"}), *layout = json_at(r, {"layout"});
    const nlohmann::json *time = json_number(r, {"time", "median_s"}), *samples = json_number(r, {"samples"});
    if (!l1_sim || !filter || !filter->is_string() || !layout || !layout->is_string() || !time || !samples)
      continue;
    const nlohmann::json* l2_sim = json_number(r, {"simulated", "lru", "L2", "misses"});
    double l1 = l1_sim->get<double>(), l2 = l2_sim ? l2_sim->get<double>() : 0.0;
    const nlohmann::json *l1_hw = json_number(r, {"measured", "l1d_fills", "value"}),
                         *l2_hw = json_number(r, {"measured", "l2_demand_misses", "value"});
    if (l1_hw && l2_hw) {
      l1 = l1_hw->get<double>();
      l2 = l2_hw->get<double>();
      source = "measured";
    }
    by_filter[filter->get<std::string>()].push_back(
        {layout->get<std::string>(), time->get<double>(), samples->get<double>(), l1, l2});
  }
  return by_filter;
}

// One filter's free fit: each layout's cost of a sample and the L1 and L2 costs of a miss by least
// squares, with standard errors, R^2, the layouts' shares and flags; or why it could not fit.
nlohmann::json free_fit(const std::string& filter, const std::vector<FitObs>& obs) {
  nlohmann::json f = {{"filter", filter}, {"observations", obs.size()}};
  // Columns: samples of each layout (its own addressing cost), then L1 and L2 misses (shared costs).
  std::vector<std::string> layouts;
  for (const FitObs& o : obs)
    if (std::find(layouts.begin(), layouts.end(), o.layout) == layouts.end()) layouts.push_back(o.layout);
  const size_t k = layouts.size() + 2;
  std::vector<std::vector<double>> x;
  std::vector<double> y;
  for (const FitObs& o : obs) {
    std::vector<double> row(k, 0.0);
    row[size_t(std::find(layouts.begin(), layouts.end(), o.layout) - layouts.begin())] = o.samples;
    row[k - 2] = o.l1;
    row[k - 1] = o.l2;
    x.push_back(row);
    y.push_back(o.time);
  }
  const LeastSquaresFit fit = obs.size() > k ? least_squares_fit(x, y) : LeastSquaresFit{};
  const std::vector<double>& b = fit.b;
  if (b.empty()) {
    f["fit"] = nullptr;
    f["reason"] = obs.size() <= k ? "no more results than coefficients (" + std::to_string(k) + ")"
                                  : "the columns are collinear (e.g. no L2 misses at all)";
    return f;
  }
  double mean = 0, ss_tot = 0, ss_res = 0;
  for (double v : y) mean += v / double(y.size());
  for (size_t i = 0; i < y.size(); ++i) {
    double pred = 0;
    for (size_t j = 0; j < k; ++j) pred += b[j] * x[i][j];
    ss_res += (y[i] - pred) * (y[i] - pred);
    ss_tot += (y[i] - mean) * (y[i] - mean);
  }
  // Standard errors from the residual variance over the degrees of freedom (obs.size() > k here).
  const size_t dof = obs.size() - k;
  std::vector<double> se(k);
  for (size_t j = 0; j < k; ++j)
    se[j] = std::sqrt(std::max(0.0, ss_res / double(dof) * fit.inverse_diagonal[j]));
  nlohmann::json flags = nlohmann::json::array();
  for (size_t j = 0; j < k; ++j) {
    const std::string name = j < layouts.size() ? "ns_per_sample of " + layouts[j]
                             : j == k - 2       ? std::string("ns_per_L1_miss")
                                                : std::string("ns_per_L2_miss");
    if (b[j] < 0)
      flags.push_back("negative " + name);
    else if (se[j] > b[j])
      flags.push_back("undetermined " + name + " (its standard error exceeds it)");
  }
  const double together = partial_correlation(obs);
  if (std::abs(together) > 0.9) {
    char text[160];
    std::snprintf(text, sizeof text,
                  "L1 and L2 misses move together beyond what the samples explain (r = %.2f): the fit "
                  "cannot tell their costs apart",
                  together);
    flags.push_back(text);
  }
  std::map<std::string, std::array<double, 3>> share;  // layout -> addressing, memory, total
  for (const FitObs& o : obs) {
    auto& s = share[o.layout];
    s[0] += b[size_t(std::find(layouts.begin(), layouts.end(), o.layout) - layouts.begin())] * o.samples;
    s[1] += b[k - 2] * o.l1 + b[k - 1] * o.l2;
    s[2] += o.time;
  }
  nlohmann::json per_layout = nlohmann::json::object();
  for (size_t j = 0; j < layouts.size(); ++j) {
    const auto& s = share[layouts[j]];
    per_layout[layouts[j]] = layout_entry(b[j], s[0], s[1], s[2]);
    per_layout[layouts[j]]["ns_per_sample_se"] = se[j] * 1e9;
  }
  f["fit"] = {{"ns_per_L1_miss", b[k - 2] * 1e9},
              {"ns_per_L1_miss_se", se[k - 2] * 1e9},
              {"ns_per_L2_miss", b[k - 1] * 1e9},
              {"ns_per_L2_miss_se", se[k - 1] * 1e9},
              {"r2", ss_tot > 0 ? 1.0 - ss_res / ss_tot : 1.0},
              {"degrees_of_freedom", dof},
              {"l1_l2_partial_correlation", together},
              {"flags", flags}};
  f["layouts"] = per_layout;
  return f;
}

}  // namespace

nlohmann::json cost_model(const nlohmann::json& results, const nlohmann::json& miss_costs) {
  std::string source;
  nlohmann::json fits = nlohmann::json::array();
  for (const auto& [filter, obs] : fit_observations(results, source)) fits.push_back(free_fit(filter, obs));
  return {{"model", "time_s = a[layout]*samples + b*L1_misses + c*L2_misses, per filter"},
          {"misses", source},
          {"fits", fits},
          {"calibrated", calibrated_model(results, miss_costs)}};
}

}  // namespace raycurve
