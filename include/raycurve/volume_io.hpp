// Volumes from files and the built-in scenes.
//
//   brain    the UNC MR brain that Debian's libvolpack1-dev ships (VolPack .den: 62-byte header, then
//            128x128x84 uint8), always the real file, never a stand-in;
//   engine   a generated 128x128x64 CT-like part: a dense block of two materials with bores and holes;
//   vessels  a generated 128^3 tree of branching tubes, mostly empty, like an aneurysm angiography.
// Generated scenes are deterministic. Sizes in a header are checked against the file before anything is
// allocated, and every bad file gets one InputError naming the file and what is wrong.
#pragma once

#include <optional>
#include <string>

#include "raycurve/volume.hpp"

namespace raycurve {

inline constexpr const char* kBrainPath = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";

// VolPack .den (either byte order).
ScalarField load_den(const std::string& path);

// Raw voxels, scanline order, little-endian: dims and type from the name (name_XxYxZ_type.raw, type uint8,
// uint16 or float32, as public volume collections name them) unless given.
enum class RawType { uint8, uint16, float32 };
struct RawSpec {
  Dims dims;
  RawType type;
};
std::optional<RawSpec> raw_spec_from_name(const std::string& path);
ScalarField load_raw(const std::string& path, const RawSpec& spec);

// NRRD (.nrrd, or a detached .nhdr header) through teem; NIfTI-1/2 (.nii, .nii.gz, either byte order)
// through niftilib. 4-D and 5-D files give their first 3-D volume, 2-D files one slice; the field's notes
// say so. Values are rescaled to [0, 1] by the volume's range.
ScalarField load_nrrd(const std::string& path);
ScalarField load_nifti(const std::string& path);

// By extension: .den, .raw, .nrrd/.nhdr, .nii/.nii.gz. `raw` overrides dims and type for .raw files.
ScalarField load_volume(const std::string& path, const std::optional<RawSpec>& raw = std::nullopt);

ScalarField engine_phantom();
ScalarField vessels_phantom();

// "brain", "engine" or "vessels"; InputError for others (and for a missing brain file, naming the package).
ScalarField load_scene(const std::string& name);
inline constexpr const char* kScenes[] = {"brain", "engine", "vessels"};
// A built-in scene by name, or else a volume file by path (load_volume): what the suite's --scene and
// --volume lists hold.
ScalarField load_scene_or_volume(const std::string& name);

}  // namespace raycurve
