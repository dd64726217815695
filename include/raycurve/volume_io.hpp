// Volumes from files and the built-in scenes.
//
//   brain    the UNC MR brain that Debian's libvolpack1-dev ships (VolPack .den: 62-byte header, then
//            128x128x84 uint8), always the real file, never a stand-in;
//   engine   a generated 128x128x64 CT-like part: a dense block of two materials with bores and holes;
//   vessels  a generated 128^3 tree of branching tubes, mostly empty, like an aneurysm angiography.
// Generated scenes are deterministic. Sizes in a header are checked against the file before anything is
// allocated, and every bad file gets one InputError naming the file and what is wrong.
#pragma once

#include <string>

#include "raycurve/volume.hpp"

namespace raycurve {

inline constexpr const char* kBrainPath = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";

// VolPack .den (either byte order).
ScalarField load_den(const std::string& path);

ScalarField engine_phantom();
ScalarField vessels_phantom();

// "brain", "engine" or "vessels"; InputError for others (and for a missing brain file, naming the package).
ScalarField load_scene(const std::string& name);
inline constexpr const char* kScenes[] = {"brain", "engine", "vessels"};

}  // namespace raycurve
