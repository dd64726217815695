#include "raycurve/transfer.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "raycurve/error.hpp"

namespace raycurve {

TransferFunction::TransferFunction(std::vector<Point> points, std::string source)
    : points_(std::move(points)), source_(std::move(source)) {
  if (points_.empty()) throw InputError("transfer function " + source_ + ": no points");
  for (size_t i = 0; i < points_.size(); ++i) {
    const Point& p = points_[i];
    for (float v : {p.density, p.colour.r, p.colour.g, p.colour.b, p.colour.a})
      if (!(v >= 0.0f && v <= 1.0f))
        throw InputError("transfer function " + source_ + ": point " + std::to_string(i) +
                         " has a value outside [0, 1]");
    if (i > 0 && !(p.density > points_[i - 1].density))
      throw InputError("transfer function " + source_ + ": densities must increase (point " +
                       std::to_string(i) + ")");
  }
  for (int k = 0; k < kTable; ++k) {
    const float d = float(k) / float(kTable - 1);
    Rgba c = points_.front().colour;
    if (d >= points_.back().density) c = points_.back().colour;
    for (size_t i = 1; i < points_.size(); ++i)
      if (d >= points_[i - 1].density && d <= points_[i].density) {
        const float f = (d - points_[i - 1].density) / (points_[i].density - points_[i - 1].density);
        const Rgba& a = points_[i - 1].colour;
        const Rgba& b = points_[i].colour;
        c = {a.r + (b.r - a.r) * f, a.g + (b.g - a.g) * f, a.b + (b.b - a.b) * f, a.a + (b.a - a.a) * f};
        break;
      }
    table_[size_t(k)] = c;
  }
}

TransferFunction TransferFunction::for_scene(const std::string& scene) {
  if (scene == "brain")  // soft tissue translucent, brighter tissue denser
    return TransferFunction({{0.0f, {0, 0, 0, 0}},
                             {0.15f, {0, 0, 0, 0}},
                             {0.3f, {0.9f, 0.6f, 0.5f, 0.05f}},
                             {0.6f, {1.0f, 0.9f, 0.8f, 0.3f}},
                             {1.0f, {1, 1, 1, 0.6f}}},
                            "default for brain");
  if (scene == "vessels")
    return TransferFunction({{0.0f, {0, 0, 0, 0}},
                             {0.2f, {0, 0, 0, 0}},
                             {0.5f, {0.8f, 0.1f, 0.1f, 0.3f}},
                             {1.0f, {1, 0.6f, 0.5f, 0.9f}}},
                            "default for vessels");
  return TransferFunction({{0.0f, {0, 0, 0, 0}},
                           {0.3f, {0, 0, 0, 0}},
                           {0.45f, {0.6f, 0.6f, 0.7f, 0.08f}},
                           {0.85f, {0.9f, 0.7f, 0.3f, 0.5f}},
                           {1.0f, {1, 1, 1, 0.8f}}},
                          "default for " + scene);
}

TransferFunction TransferFunction::from_json(const std::string& text, const std::string& name) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError("transfer function " + name + ": not JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object() || !j.contains("points") || !j["points"].is_array())
    throw InputError("transfer function " + name + ": expected {\"points\": [[density, r, g, b, a], ...]}");
  std::vector<Point> points;
  for (const auto& p : j["points"]) {
    if (!p.is_array() || p.size() != 5)
      throw InputError("transfer function " + name + ": point " + std::to_string(points.size()) +
                       " is not [density, r, g, b, a]");
    float v[5];
    for (int i = 0; i < 5; ++i) {
      if (!p[size_t(i)].is_number())
        throw InputError("transfer function " + name + ": point " + std::to_string(points.size()) +
                         " holds a non-number");
      // Through double: a value beyond float's range becomes NaN, which the constructor refuses.
      const double d = p[size_t(i)].get<double>();
      v[i] = std::isfinite(d) && std::abs(d) <= 1e30 ? float(d) : std::nanf("");
    }
    points.push_back({v[0], {v[1], v[2], v[3], v[4]}});
  }
  return TransferFunction(std::move(points), name);
}

TransferFunction TransferFunction::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("transfer function " + path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_json(ss.str(), path);
}

}  // namespace raycurve
