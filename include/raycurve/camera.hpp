// Cameras around a volume: 17 deterministic view directions spread over the sphere (the thesis averages
// its misses over seventeen camera positions), orthographic or perspective, and the primary rays.
//
// The 17 directions: the 6 axes, the 8 cube diagonals and 3 face diagonals ((1,1,0), (0,1,1), (1,0,1),
// normalised), so views along the axes, where rays run parallel to the volume's faces, are among them.
#pragma once

#include <array>
#include <cstdint>

#include "raycurve/geometry.hpp"
#include "raycurve/layout.hpp"

namespace raycurve {

inline constexpr int kCameraCount = 17;

enum class Projection { orthographic, perspective };

// View direction of camera i (0..16), unit length, pointing at the volume's centre.
Vec3 camera_direction(int index);

struct Camera {
  Vec3 eye, forward, right, up;  // right and up span the image plane; all unit and orthogonal
  Projection projection = Projection::orthographic;
  float half_width = 1, half_height = 1;  // orthographic: extent in voxels; perspective: tan(fov/2) scaled
};

// A camera looking at a volume of dims `d` (voxel centres at integer coordinates) along camera_direction,
// framing the volume's bounding sphere for an image of aspect width/height.
Camera make_camera(const Dims& d, int index, Projection projection, int width, int height);

// The primary ray through the centre of pixel (px, py); direction unit length.
void primary_ray(const Camera& c, int width, int height, int px, int py, Vec3& origin, Vec3& direction);

}  // namespace raycurve
