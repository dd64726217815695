// 1-D transfer functions: piecewise-linear RGBA over density in [0, 1], with a default per scene, and
// loaded from JSON: {"points": [[density, r, g, b, a], ...]} with densities increasing in [0, 1] and
// colours and opacity in [0, 1]. Opacity is per unit step (one voxel); the renderer corrects it for its
// step size.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace raycurve {

struct Rgba {
  float r = 0, g = 0, b = 0, a = 0;
};

class TransferFunction {
 public:
  struct Point {
    float density;
    Rgba colour;
  };
  // Throws InputError when points are empty, out of [0, 1], NaN, or not increasing in density.
  explicit TransferFunction(std::vector<Point> points, std::string source = "given");

  // Tabulated at 1024 densities, read with linear interpolation: cheap and smooth at every step.
  // Densities are clamped to [0, 1]; NaN reads as 0 (no NaN reaches the table index or the image).
  Rgba operator()(float density) const {
    const float x = (!(density > 0) ? 0 : density > 1 ? 1 : density) * float(kTable - 1);
    const int i = int(x);
    const int j = i + 1 < kTable ? i + 1 : i;
    const float f = x - float(i);
    const Rgba& p = table_[size_t(i)];
    const Rgba& q = table_[size_t(j)];
    return {p.r + (q.r - p.r) * f, p.g + (q.g - p.g) * f, p.b + (q.b - p.b) * f, p.a + (q.a - p.a) * f};
  }
  const std::vector<Point>& points() const { return points_; }
  const std::string& source() const { return source_; }

  static TransferFunction for_scene(const std::string& scene);
  // JSON text as above; `name` goes into error messages.
  static TransferFunction from_json(const std::string& text, const std::string& name);
  static TransferFunction load(const std::string& path);

 private:
  static constexpr int kTable = 1024;
  std::vector<Point> points_;
  std::array<Rgba, kTable> table_{};
  std::string source_;
};

}  // namespace raycurve
