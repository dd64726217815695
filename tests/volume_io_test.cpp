#include "raycurve/volume_io.hpp"

#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "raycurve/error.hpp"
#include "support.hpp"

using namespace raycurve;
using raycurve::test::scratch;
using raycurve::test::scratch_file;
using raycurve::test::slurp;

TEST_CASE("The real UNC brain loads: 128x128x84 from Debian's libvolpack1-dev", "[volume_io]") {
  const ScalarField f = load_scene("brain");
  CHECK(f.dims == Dims{128, 128, 84});
  REQUIRE(f.values.size() == 128u * 128u * 84u);
  double sum = 0;
  size_t nonzero = 0;
  for (float v : f.values) {
    sum += v;
    nonzero += v > 0.05f;
  }
  CHECK(nonzero > f.values.size() / 10);  // an MR head, not an empty box
  CHECK(sum / double(f.values.size()) < 0.5);
}

TEST_CASE("Bad .den files are refused before anything large is allocated", "[volume_io]") {
  const std::string good = slurp(kBrainPath);
  REQUIRE(good.size() == 62 + 128u * 128u * 84u);
  const std::string truncated = scratch_file("t.den", good.substr(0, good.size() - 100));
  CHECK_THROWS_WITH(load_den(truncated), Catch::Contains("bytes, but the header declares"));
  CHECK_THROWS_WITH(load_den(scratch_file("longer.den", good + "x")), Catch::Contains("header declares"));
  std::string magic = good;
  magic[0] = 7;
  CHECK_THROWS_WITH(load_den(scratch_file("magic.den", magic)), Catch::Contains("bad magic"));
  std::string claim = good.substr(0, 62);
  claim[50] = char(0xff), claim[51] = char(0x7f);  // x length 32767
  claim[58] = char(0xff), claim[59] = char(0xff), claim[60] = char(0xff), claim[61] = char(0x7f);
  CHECK_THROWS_WITH(load_den(scratch_file("claim.den", claim)), Catch::Contains("inconsistent"));
  CHECK_THROWS_WITH(load_den(scratch_file("short.den", "ab")), Catch::Contains("shorter than a .den header"));
  CHECK_THROWS_WITH(load_den("/nonexistent/x.den"), Catch::Contains("/nonexistent/x.den"));
  CHECK_THROWS_WITH(load_scene("teapot"), Catch::Contains("unknown scene"));
}

TEST_CASE("Generated scenes are deterministic and shaped like the thesis's", "[volume_io]") {
  const ScalarField e1 = engine_phantom(), e2 = engine_phantom();
  CHECK(e1.dims == Dims{128, 128, 64});
  CHECK(e1.values == e2.values);
  const ScalarField v = vessels_phantom();
  CHECK(v.dims == Dims{128, 128, 128});
  CHECK(v.values == vessels_phantom().values);
  auto zero_fraction = [](const ScalarField& f) {
    size_t z = 0;
    for (float x : f.values) z += x == 0.0f;
    return double(z) / double(f.values.size());
  };
  CHECK(zero_fraction(v) > 0.9);   // sparse, like the aneurysm
  CHECK(zero_fraction(e1) < 0.7);  // dense, like the engine
  // Two materials and air in the engine.
  bool low = false, high = false;
  for (float x : e1.values) {
    low |= x > 0.3f && x < 0.6f;
    high |= x > 0.8f;
  }
  CHECK(low);
  CHECK(high);
}

#include <nifti1_io.h>
#include <teem/nrrd.h>
#include <zlib.h>
#include <cstring>

namespace {

// A 6x5x4 ramp written through teem.
std::string write_nrrd(const std::string& name, unsigned dim) {
  static std::vector<uint16_t> data(6 * 5 * 4 * 2);
  for (size_t i = 0; i < data.size(); ++i) data[i] = uint16_t(i * 10);
  Nrrd* n = nrrdNew();
  const size_t sizes[4] = {6, 5, 4, 2};
  REQUIRE(nrrdWrap_nva(n, data.data(), nrrdTypeUShort, dim, sizes) == 0);
  const std::string path = (scratch() / name).string();
  REQUIRE(nrrdSave(path.c_str(), n, nullptr) == 0);
  nrrdNix(n);
  return path;
}

std::string write_nifti(const std::string& name, int ndim) {
  const int dims[8] = {ndim, 6, 5, 4, ndim >= 4 ? 3 : 1, 1, 1, 1};
  nifti_image* nim = nifti_make_new_nim(dims, DT_FLOAT32, 1);
  REQUIRE(nim != nullptr);
  float* v = static_cast<float*>(nim->data);
  for (size_t i = 0; i < nim->nvox; ++i) v[i] = float(i);
  const std::string path = (scratch() / name).string();
  REQUIRE(nifti_set_filenames(nim, path.c_str(), 0, 1) == 0);
  nifti_image_write(nim);
  nifti_image_free(nim);
  return path;
}

}  // namespace

TEST_CASE("NRRD files load through teem, attached or detached, with their sizes checked", "[volume_io]") {
  const ScalarField f = load_volume(write_nrrd("a.nrrd", 3));
  CHECK(f.dims == Dims{6, 5, 4});
  CHECK(f.values.front() == 0.0f);
  CHECK(f.values.back() == 1.0f);
  CHECK(f.at(1, 0, 0) == Approx(1.0f / 119.0f));
  const ScalarField four = load_volume(write_nrrd("b.nrrd", 4));
  CHECK(four.dims == Dims{6, 5, 4});
  REQUIRE(four.notes.size() == 1);
  CHECK_THAT(four.notes[0], Catch::Contains("first 3-D volume"));
  const ScalarField flat = load_volume(write_nrrd("c.nrrd", 2));
  CHECK(flat.dims == Dims{6, 5, 1});
  CHECK_THAT(flat.notes[0], Catch::Contains("one slice"));
  const std::string nhdr = write_nrrd("d.nhdr", 3);
  CHECK(load_volume(nhdr).dims == Dims{6, 5, 4});
  // A detached header whose data file is gone, or too short, is refused naming the file.
  std::string data_file;
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(nhdr).parent_path()))
    if (e.path().string().rfind((scratch() / "d.").string(), 0) == 0 && e.path().extension() != ".nhdr")
      data_file = e.path().string();
  REQUIRE_FALSE(data_file.empty());
  std::filesystem::resize_file(data_file, 10);
  CHECK_THROWS_WITH(load_volume(nhdr), Catch::Contains(nhdr));
  std::filesystem::remove(data_file);
  CHECK_THROWS_WITH(load_volume(nhdr), Catch::Contains(nhdr));
  CHECK_THROWS_WITH(load_volume(scratch_file("junk.nrrd", "NRRD0004\ngarbage\n")),
                    Catch::Contains("junk.nrrd"));
  // A header claiming terabytes is refused before anything is allocated.
  CHECK_THROWS_WITH(load_volume(scratch_file("huge.nrrd",
                                             "NRRD0004\ntype: float\ndimension: 3\nsizes: 100000 100000 "
                                             "100000\nendian: little\nencoding: raw\n\n")),
                    Catch::Contains("memory"));
}

TEST_CASE("NIfTI files load through niftilib: .nii, .nii.gz, 4-D", "[volume_io]") {
  const ScalarField f = load_volume(write_nifti("a.nii", 3));
  CHECK(f.dims == Dims{6, 5, 4});
  CHECK(f.at(5, 4, 3) == 1.0f);
  const ScalarField gz = load_volume(write_nifti("b.nii.gz", 3));
  CHECK(gz.values == f.values);
  const ScalarField four = load_volume(write_nifti("c.nii", 4));
  CHECK(four.dims == Dims{6, 5, 4});
  CHECK_THAT(four.notes.at(0), Catch::Contains("4-D"));
  CHECK(four.values == f.values);  // the first of three volumes, rescaled by its own range
  // Truncated data, gzip that is not gzip, and a non-NIfTI file are refused.
  const std::string nii = write_nifti("d.nii", 3);
  std::filesystem::resize_file(nii, 400);
  CHECK_THROWS_WITH(load_volume(nii), Catch::Contains("d.nii"));
  CHECK_THROWS_AS(load_volume(scratch_file("e.nii.gz", "this is not gzip at all")), InputError);
  CHECK_THROWS_AS(load_volume(scratch_file("f.nii", std::string(400, 'x'))), InputError);
}

TEST_CASE("NIfTI files of the other byte order read the same", "[volume_io]") {
  // A .nii written by hand in the opposite byte order of this machine: niftilib's header, swapped, then
  // the four extension bytes and the swapped data.
  const int dims[8] = {3, 6, 5, 4, 1, 1, 1, 1};
  nifti_image* nim = nifti_make_new_nim(dims, DT_FLOAT32, 1);
  REQUIRE(nim != nullptr);
  std::vector<float> values(nim->nvox);
  for (size_t i = 0; i < values.size(); ++i) values[i] = float(i) * 0.5f;
  nim->iname_offset = 352;
  nifti_1_header h = nifti_convert_nim2nhdr(nim);
  nifti_image_free(nim);
  std::memcpy(h.magic, "n+1", 4);
  h.vox_offset = 352;
  swap_nifti_header(&h, 1);
  nifti_swap_4bytes(values.size(), values.data());
  std::string bytes(reinterpret_cast<const char*>(&h), sizeof h);
  bytes.append(4, '\0');
  bytes.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
  const ScalarField swapped = load_volume(scratch_file("swapped.nii", bytes));
  CHECK(swapped.dims == Dims{6, 5, 4});
  CHECK(swapped.values == load_volume(write_nifti("native.nii", 3)).values);
}

TEST_CASE("Raw files take dims and type from their name or from the caller", "[volume_io]") {
  const auto spec = raw_spec_from_name("/data/head_8x4x2_uint16.raw");
  REQUIRE(spec);
  CHECK(spec->dims == Dims{8, 4, 2});
  CHECK(spec->type == RawType::uint16);
  CHECK_FALSE(raw_spec_from_name("head.raw"));
  CHECK_FALSE(raw_spec_from_name("head_8x4_uint8.raw"));
  CHECK_FALSE(raw_spec_from_name("head_8x4x2_int64.raw"));
  std::string bytes(8 * 4 * 2 * 2, '\0');
  bytes[2] = char(0xff), bytes[3] = char(0xff);  // voxel 1 = 65535
  const std::string path = scratch_file("vol_8x4x2_uint16.raw", bytes);
  const ScalarField f = load_volume(path);
  CHECK(f.at(1, 0, 0) == 1.0f);
  CHECK(f.at(0, 0, 0) == 0.0f);
  CHECK_THROWS_WITH(load_volume(scratch_file("vol_9x4x2_uint16.raw", bytes)), Catch::Contains("bytes"));
  CHECK(load_volume(path, RawSpec{{16, 4, 2}, RawType::uint8}).dims == Dims{16, 4, 2});
  CHECK_THROWS_WITH(load_volume(scratch_file("plain.raw", bytes)), Catch::Contains("--dims"));
  CHECK_THROWS_WITH(load_volume(scratch_file("x.vtk", bytes)), Catch::Contains("unknown volume format"));
}

TEST_CASE("Compressed NIfTI must decompress to what its header claims, checked before allocating",
          "[volume_io]") {
  // A valid 6x5x4 float file, then its header edited to claim 1000x1000x500 floats (2 GB) and recompressed:
  // refused after counting the stream, without niftilib allocating the claim.
  const std::string nii = write_nifti("claim.nii", 3);
  std::string bytes = slurp(nii);
  REQUIRE(bytes.size() > 352);
  int16_t dim[8];
  std::memcpy(dim, bytes.data() + 40, sizeof dim);
  dim[1] = 1000, dim[2] = 1000, dim[3] = 500;
  std::memcpy(bytes.data() + 40, dim, sizeof dim);
  const std::string gz = (scratch() / "claim.nii.gz").string();
  gzFile out = gzopen(gz.c_str(), "wb");
  REQUIRE(out != nullptr);
  REQUIRE(gzwrite(out, bytes.data(), unsigned(bytes.size())) == int(bytes.size()));
  gzclose(out);
  CHECK_THROWS_WITH(load_volume(gz), Catch::Contains("decompresses to") && Catch::Contains("2000000352"));
  // The same file uncompressed is refused by its size, and 2-D files read as one slice.
  CHECK_THROWS_WITH(load_volume(scratch_file("claim2.nii", bytes)), Catch::Contains("the header needs"));
  const ScalarField slice = load_volume(write_nifti("flat.nii", 2));
  CHECK(slice.dims.z == 1);
  CHECK_THAT(slice.notes.at(0), Catch::Contains("one slice"));
}

TEST_CASE(
    "Unsupported voxel types, 5-D and 1-D files, zero and overflowing sizes are refused or read as said",
    "[volume_io]") {
  // NRRD: a 'block' type (opaque bytes) is refused naming the type; a 1-D file is refused; zero sizes too.
  CHECK_THROWS_WITH(load_volume(scratch_file("block.nrrd",
                                             "NRRD0004\ntype: block\nblock size: 2\ndimension: 3\n"
                                             "sizes: 2 2 2\nencoding: raw\n\n" +
                                                 std::string(16, 'x'))),
                    Catch::Contains("block.nrrd"));
  CHECK_THROWS_WITH(load_volume(scratch_file("line.nrrd",
                                             "NRRD0004\ntype: uint8\ndimension: 1\nsizes: 8\n"
                                             "encoding: raw\n\n" +
                                                 std::string(8, 'x'))),
                    Catch::Contains("1-D"));
  CHECK_THROWS_AS(load_volume(scratch_file("zero.nrrd",
                                           "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 0 2\n"
                                           "encoding: raw\n\n")),
                  InputError);
  CHECK_THROWS_AS(load_volume(scratch_file("over.nrrd",
                                           "NRRD0004\ntype: uint8\ndimension: 3\nsizes: "
                                           "4294967296 4294967296 4294967296\nencoding: raw\n\n")),
                  InputError);
  // NIfTI: 5-D gives its first 3-D volume; a complex datatype is refused naming it.
  const int dims5[8] = {5, 3, 2, 2, 2, 2, 1, 1};
  nifti_image* nim = nifti_make_new_nim(dims5, DT_FLOAT32, 1);
  REQUIRE(nim != nullptr);
  float* v = static_cast<float*>(nim->data);
  for (size_t i = 0; i < nim->nvox; ++i) v[i] = float(i % 12);
  const std::string five = (scratch() / "five.nii").string();
  REQUIRE(nifti_set_filenames(nim, five.c_str(), 0, 1) == 0);
  nifti_image_write(nim);
  nifti_image_free(nim);
  const ScalarField f = load_volume(five);
  CHECK(f.dims == Dims{3, 2, 2});
  CHECK_THAT(f.notes.at(0), Catch::Contains("5-D"));
  const int dims3[8] = {3, 2, 2, 2, 1, 1, 1, 1};
  nim = nifti_make_new_nim(dims3, DT_COMPLEX64, 1);
  REQUIRE(nim != nullptr);
  const std::string complex = (scratch() / "complex.nii").string();
  REQUIRE(nifti_set_filenames(nim, complex.c_str(), 0, 1) == 0);
  nifti_image_write(nim);
  nifti_image_free(nim);
  CHECK_THROWS_WITH(load_volume(complex), Catch::Contains("datatype"));
}

TEST_CASE("NRRD data must fit in the bytes there are before teem allocates the header's claim",
          "[volume_io]") {
  // 100 MB claimed, 10 bytes given: refused by the size check, for raw, hex, text and gzip encodings.
  for (const char* encoding : {"raw", "hex", "ascii", "gzip"}) {
    INFO(encoding);
    const std::string text =
        std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1000 1000 100\nencoding: ") + encoding +
        "\n\n0123456789";
    CHECK_THROWS_WITH(load_volume(scratch_file(std::string("claim-") + encoding + ".nrrd", text)),
                      Catch::Contains("the header claims 100000000 bytes of " + std::string(encoding)));
  }
  // Detached: the data file's size counts, and a missing data file is named.
  const std::string data = scratch_file("claim-data.raw", std::string(64, 'x'));
  const std::string nhdr = scratch_file("claim.nhdr",
                                        "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 8 8 2\nencoding: raw\n"
                                        "data file: " +
                                            data + "\n");
  CHECK_THROWS_WITH(load_volume(nhdr), Catch::Contains("its data files hold 64 bytes"));
  const std::string gone = scratch_file("gone.nhdr",
                                        "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n"
                                        "data file: /nonexistent/data.raw\n");
  CHECK_THROWS_WITH(load_volume(gone),
                    Catch::Contains("gone.nhdr") && Catch::Contains("/nonexistent/data.raw"));
  // Exactly enough is read.
  const std::string fits = scratch_file("fits.nhdr",
                                        "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 8 8 1\nencoding: raw\n"
                                        "data file: " +
                                            data + "\n");
  CHECK(load_volume(fits).dims == Dims{8, 8, 1});
}
