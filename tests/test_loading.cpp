// Loading: OBJ/MTL through tinyobjloader, textures, procedural scenes, placement, transforms, PNG.
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "pipeline/framebuffer.h"
#include "present/png_writer.h"
#include "scene/mesh.h"
#include "scene/model.h"
#include "scene/obj_loader.h"
#include "scene/procedural.h"
#include "scene/texture.h"

namespace tr {
namespace {

namespace fs = std::filesystem;

const std::string kAssets = TILERAST_ASSET_DIR;

// A fresh directory per test, removed afterwards, for the small bad-input files.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("tilerast_loading_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + "_" +
             (info ? info->name() : "x"));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string write(const std::string& name, const std::string& content) const {
    const fs::path p = path_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << content;
    return p.string();
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

const char* kTriangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

void expect_unit_normals(const Mesh& mesh) {
  ASSERT_EQ(mesh.normals.size(), mesh.positions.size());
  for (const glm::vec3& n : mesh.normals) ASSERT_NEAR(glm::length(n), 1.0f, 1e-5f);
}

void expect_placed(Model& model) {
  normalize_placement(model);
  float max_dist = 0.0f;
  for (const glm::vec3& p : model.mesh.positions) max_dist = std::max(max_dist, glm::length(p));
  EXPECT_NEAR(max_dist, 1.0f, 1e-5f);
  const glm::vec3 c = (model.bbox_min + model.bbox_max) * 0.5f;
  EXPECT_NEAR(c.x, 0.0f, 1e-5f);
  EXPECT_NEAR(c.y, 0.0f, 1e-5f);
  EXPECT_NEAR(c.z, 0.0f, 1e-5f);
  for (const glm::vec3& p : model.mesh.positions) ASSERT_LE(glm::length(p - model.bounds.center), model.bounds.radius);
}

// Fraction of vertices whose normal points away from the (placed) model's centre.
double outward_fraction(const Mesh& mesh) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) out += glm::dot(mesh.normals[i], mesh.positions[i]) > 0.0f;
  return static_cast<double>(out) / static_cast<double>(mesh.positions.size());
}

// A closed, outward-wound mesh encloses a positive volume, and its vertex normals agree with the
// faces around them.
void expect_outward(const Mesh& mesh, double min_radial) {
  double volume6 = 0.0;
  std::size_t agree = 0, corners = 0;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const uint32_t* ix = &mesh.indices[3 * t];
    const glm::dvec3 a(mesh.positions[ix[0]]), b(mesh.positions[ix[1]]), c(mesh.positions[ix[2]]);
    const glm::dvec3 fn = glm::cross(b - a, c - a);
    volume6 += glm::dot(a, glm::cross(b, c));
    if (glm::dot(fn, fn) == 0.0) continue;
    for (int k = 0; k < 3; ++k, ++corners) agree += glm::dot(glm::dvec3(mesh.normals[ix[k]]), fn) > 0.0;
  }
  EXPECT_GT(volume6, 0.0);
  EXPECT_GT(static_cast<double>(agree) / static_cast<double>(corners), 0.98);
  EXPECT_GT(outward_fraction(mesh), min_radial);
}

void expect_consistent(const Model& m) {
  const Mesh& mesh = m.mesh;
  ASSERT_EQ(mesh.indices.size() % 3, 0u);
  ASSERT_EQ(mesh.triangle_material.size(), mesh.triangle_count());
  ASSERT_EQ(mesh.uvs.size(), mesh.positions.size());
  ASSERT_FALSE(m.materials.empty());
  for (uint32_t i : mesh.indices) ASSERT_LT(i, mesh.vertex_count());
  for (uint16_t mat : mesh.triangle_material) ASSERT_LT(mat, m.materials.size());
}

// ---- assets ----------------------------------------------------------------------------------

struct AssetCase {
  const char* file;
  std::size_t triangles;
};

class AssetLoad : public ::testing::TestWithParam<AssetCase> {};

TEST_P(AssetLoad, LoadsPlacesAndHasUnitNormals) {
  LoadWarnings warnings;
  Model model = load_obj(kAssets + "/" + GetParam().file, &warnings);
  EXPECT_TRUE(warnings.messages.empty()) << warnings.messages.front();
  EXPECT_EQ(model.mesh.triangle_count(), GetParam().triangles);
  expect_consistent(model);
  expect_unit_normals(model.mesh);
  expect_placed(model);
}

INSTANTIATE_TEST_SUITE_P(Assets, AssetLoad,
                         ::testing::Values(AssetCase{"cow.obj", 5804}, AssetCase{"stanford-bunny.obj", 69451},
                                           AssetCase{"teapot.obj", 6320}, AssetCase{"suzanne.obj", 968},
                                           AssetCase{"spot/spot.obj", 5856}),
                         [](const auto& p) {
                           std::string n = p.param.file;
                           n = n.substr(n.rfind('/') + 1);
                           n = n.substr(0, n.find('.'));
                           for (char& c : n) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
                           return n;
                         });

TEST(Assets, SuzanneQuadsAreTriangulatedAndKeepFileNormals) {
  Model m = load_obj(kAssets + "/suzanne.obj");
  EXPECT_EQ(m.mesh.triangle_count(), 968u);  // 468 quads + 32 triangles
  expect_unit_normals(m.mesh);
}

TEST(Assets, SpotIsTexturedWithComputedOutwardNormals) {
  Model m = load_obj(kAssets + "/spot/spot.obj");
  ASSERT_EQ(m.materials.size(), 1u);
  EXPECT_EQ(m.materials[0].name, "spot");
  ASSERT_NE(m.materials[0].texture, nullptr);
  EXPECT_EQ(m.materials[0].texture->width, 1024);
  EXPECT_EQ(m.materials[0].texture->height, 1024);
  EXPECT_EQ(m.materials[0].texture->texels.size(), 1024u * 1024u);
  EXPECT_NE(m.materials[0].texture->source.find("spot_texture.png"), std::string::npos);
  for (uint16_t mat : m.mesh.triangle_material) ASSERT_EQ(mat, 0);
  bool any_uv = false;
  for (const glm::vec2& uv : m.mesh.uvs) any_uv |= uv != glm::vec2(0.0f);
  EXPECT_TRUE(any_uv);
  normalize_placement(m);
  expect_outward(m.mesh, 0.85);  // a cow: legs, ears and horns face inward in places
}

TEST(Assets, BunnyNormalsPointOutward) {
  Model m = load_obj(kAssets + "/stanford-bunny.obj");
  EXPECT_EQ(m.materials.size(), 1u);  // the default
  EXPECT_EQ(m.materials[0].texture, nullptr);
  normalize_placement(m);
  expect_outward(m.mesh, 0.8);
}

// ---- procedural ------------------------------------------------------------------------------

TEST(Procedural, SphereCountsAndWinding) {
  Model m = make_uv_sphere();
  const Mesh& mesh = m.mesh;
  EXPECT_EQ(mesh.triangle_count(), 1048576u);
  EXPECT_EQ(mesh.vertex_count(), 513u * 1025u);  // seam and pole vertices are not merged
  expect_consistent(m);
  expect_unit_normals(mesh);
  ASSERT_NE(m.materials[0].texture, nullptr);

  std::size_t degenerate = 0;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const glm::vec3 a = mesh.positions[mesh.indices[3 * t]], b = mesh.positions[mesh.indices[3 * t + 1]],
                    c = mesh.positions[mesh.indices[3 * t + 2]];
    const glm::vec3 n = glm::cross(b - a, c - a);
    if (a == b || b == c || a == c) {
      ++degenerate;
      ASSERT_EQ(n, glm::vec3(0.0f)) << t;
      continue;
    }
    ASSERT_GT(glm::dot(n, a + b + c), 0.0f) << "triangle " << t << " is not counter-clockwise from outside";
  }
  EXPECT_EQ(degenerate, 2u * 1024u);  // one per cell of the first and the last ring
  // The pole triangles are the second of each top cell and the first of each bottom cell.
  const glm::vec3 p0 = mesh.positions[mesh.indices[3]], p2 = mesh.positions[mesh.indices[5]];
  EXPECT_EQ(p0, p2);

  // Vertex (r, s) and its UV, as SCENES.md defines them.
  const auto at = [&](int r, int s) { return static_cast<std::size_t>(r) * 1025 + s; };
  EXPECT_EQ(mesh.positions[at(0, 0)], glm::vec3(0.0f, 1.0f, 0.0f));
  EXPECT_NEAR(mesh.positions[at(256, 256)].z, -1.0f, 1e-6f);
  EXPECT_NEAR(mesh.positions[at(256, 0)].x, 1.0f, 1e-6f);
  EXPECT_EQ(mesh.uvs[at(0, 0)], glm::vec2(0.0f, 1.0f));
  EXPECT_EQ(mesh.uvs[at(512, 1024)], glm::vec2(1.0f, 0.0f));
  EXPECT_EQ(mesh.uvs[at(128, 512)], glm::vec2(0.5f, 0.75f));
  EXPECT_EQ(mesh.positions[at(100, 0)], mesh.positions[at(100, 1024)]);  // a closed seam

  Model placed = m;
  expect_placed(placed);
}

TEST(Procedural, ComputedSphereNormalsPointOutward) {
  Model m = make_uv_sphere(64, 32);
  EXPECT_EQ(m.mesh.triangle_count(), 2u * 64u * 32u);
  EXPECT_EQ(m.mesh.vertex_count(), 33u * 65u);
  compute_vertex_normals(m.mesh);
  expect_unit_normals(m.mesh);
  expect_outward(m.mesh, 0.999);
  for (std::size_t i = 0; i < m.mesh.vertex_count(); ++i) {
    ASSERT_GT(glm::dot(m.mesh.normals[i], m.mesh.positions[i]), 0.99f) << i;
  }
  // Vertices sharing a position (the seam, the poles) share the normal.
  EXPECT_EQ(m.mesh.normals[5 * 65], m.mesh.normals[5 * 65 + 64]);
  EXPECT_EQ(m.mesh.normals[0], m.mesh.normals[17]);
  EXPECT_THROW(make_uv_sphere(2, 8), std::invalid_argument);
  EXPECT_THROW(make_uv_sphere(100000, 100000), std::invalid_argument);
}

TEST(Procedural, Quads64) {
  Model m = make_quads64();
  const Mesh& mesh = m.mesh;
  EXPECT_EQ(mesh.triangle_count(), 128u);
  EXPECT_EQ(mesh.vertex_count(), 256u);
  expect_consistent(m);
  ASSERT_NE(m.materials[0].texture, nullptr);
  for (const glm::vec3& n : mesh.normals) ASSERT_EQ(n, glm::vec3(0.0f, 0.0f, 1.0f));
  // Back to front: quad 63 first, then each next one nearer.
  EXPECT_FLOAT_EQ(mesh.positions[0].z, -(0.5f + 63.0f / 16.0f));
  EXPECT_FLOAT_EQ(mesh.positions[mesh.vertex_count() - 1].z, -0.5f);
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const glm::vec3 a = mesh.positions[mesh.indices[3 * t]], b = mesh.positions[mesh.indices[3 * t + 1]],
                    c = mesh.positions[mesh.indices[3 * t + 2]];
    ASSERT_GT(glm::cross(b - a, c - a).z, 0.0f);  // CCW seen from +Z, where the camera is
    if (t + 2 < mesh.triangle_count()) {
      ASSERT_LE(a.z, mesh.positions[mesh.indices[3 * (t + 2)]].z);
    }
  }
  for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
    const glm::vec3 p = mesh.positions[v];
    const glm::vec2 uv = mesh.uvs[v];
    ASSERT_EQ(uv.x, p.x > 0.0f ? 1.0f : 0.0f);
    ASSERT_EQ(uv.y, p.y > 0.0f ? 1.0f : 0.0f);
    ASSERT_EQ(std::abs(p.x), 1.6f);
    ASSERT_EQ(std::abs(p.y), 0.9f);
  }
}

TEST(Texture, Checker) {
  const Texture t = make_checker_texture();
  ASSERT_EQ(t.width, 256);
  ASSERT_EQ(t.height, 256);
  const uint32_t white = pack_rgba(255, 255, 255), dark = pack_rgba(64, 64, 64);
  EXPECT_EQ(t.texel(0, 0), white);
  EXPECT_EQ(t.texel(31, 31), white);
  EXPECT_EQ(t.texel(32, 0), dark);
  EXPECT_EQ(t.texel(0, 32), dark);
  EXPECT_EQ(t.texel(32, 32), white);
  EXPECT_EQ(t.texel(100, 40), white);  // 3 + 1
  EXPECT_EQ(t.texel(100, 70), dark);   // 3 + 2
  EXPECT_EQ(t.texel(255, 255), white); // 7 + 7
  EXPECT_EQ(t.texel(0, 255), dark);    // UV (0, 0) is the bottom-left texel: a dark square
}

// ---- placement and transforms -----------------------------------------------------------------

TEST(Transform, SeedWorkedExample) {
  Transform t;
  t.scale = glm::vec3(0.5f);
  t.rotation_deg = glm::vec3(0.0f, 45.0f, 0.0f);
  t.translation = glm::vec3(0.0f, 0.0f, -5.0f);
  const glm::vec4 w = t.matrix() * glm::vec4(1.0f, 1.0f, 1.0f, 1.0f);
  EXPECT_NEAR(w.x, 0.707107f, 1e-5f);
  EXPECT_NEAR(w.y, 0.5f, 1e-5f);
  EXPECT_NEAR(w.z, -5.0f, 1e-5f);
  EXPECT_FLOAT_EQ(w.w, 1.0f);
}

TEST(Transform, OrderIsZYX) {
  Transform t;
  t.rotation_deg = glm::vec3(90.0f, 90.0f, 0.0f);  // Rx first, then Ry
  const glm::vec4 w = t.matrix() * glm::vec4(0.0f, 1.0f, 0.0f, 1.0f);
  // Rx(90) takes +Y to +Z; Ry(90) takes +Z to +X.
  EXPECT_NEAR(w.x, 1.0f, 1e-6f);
  EXPECT_NEAR(w.y, 0.0f, 1e-6f);
  EXPECT_NEAR(w.z, 0.0f, 1e-6f);
}

TEST(Placement, OffCentreModelAndWorldBounds) {
  Model m;
  m.mesh.positions = {{10, 20, 30}, {14, 20, 30}, {10, 22, 30}, {10, 20, 31}};
  m.mesh.indices = {0, 1, 2};
  m.update_bounds();
  EXPECT_EQ(m.bbox_min, glm::vec3(10, 20, 30));
  EXPECT_EQ(m.bbox_max, glm::vec3(14, 22, 31));
  for (const glm::vec3& p : m.mesh.positions) EXPECT_LE(glm::length(p - m.bounds.center), m.bounds.radius);
  expect_placed(m);

  ModelInstance inst{&m, {}, std::nullopt};
  inst.transform.translation = glm::vec3(3, -2, 7);
  inst.transform.rotation_deg = glm::vec3(10, 70, -30);
  inst.transform.scale = glm::vec3(2.0f, -3.0f, 0.5f);
  const BoundingSphere b = inst.world_bounds();
  const glm::mat4 mat = inst.transform.matrix();
  for (const glm::vec3& p : m.mesh.positions) {
    const glm::vec3 w(mat * glm::vec4(p, 1.0f));
    EXPECT_LE(glm::length(w - b.center), b.radius);
  }
  EXPECT_NEAR(b.radius, m.bounds.radius * 3.0f, 1e-4f);
}

// ---- bad input --------------------------------------------------------------------------------

void expect_load_error(const std::string& path, const std::string& fragment) {
  try {
    load_obj(path);
    ADD_FAILURE() << path << ": loaded, expected an error containing '" << fragment << "'";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(path + ": ", 0), 0u) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
  }
}

TEST(BadInput, MissingFile) {
  TempDir d;
  expect_load_error(d.file("nope.obj"), "not found");
}

// A file that could not even be looked at is not called missing: the system's reason is given
// (a symbolic link loop, a name too long; a directory on the way that may not be searched, which
// root, who runs these tests in CI, never meets). Each had been "file not found".
TEST(BadInput, UnreachableFileSaysWhy) {
  TempDir d;
  const std::string loop = d.file("loop.obj");
  std::filesystem::create_symlink(loop, loop);
  expect_load_error(loop, "Too many levels of symbolic links");
  try {
    load_texture(loop);
    ADD_FAILURE() << "loaded " << loop;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("Too many levels of symbolic links"), std::string::npos) << e.what();
  }
  expect_load_error(d.file(std::string(300, 'x') + ".obj"), "File name too long");
  LoadWarnings w;
  load_obj(d.write("m.obj", "mtllib loop.obj\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), &w);
  std::string all;
  for (const std::string& line : w.messages) all += line + "\n";
  EXPECT_NE(all.find("loop.obj ] Too many levels of symbolic links; ignored"), std::string::npos) << all;
}

TEST(BadInput, Directory) {
  TempDir d;
  expect_load_error(d.file(""), "directory");
}

TEST(BadInput, EmptyFile) {
  TempDir d;
  expect_load_error(d.write("empty.obj", ""), "no faces");
}

TEST(BadInput, VerticesButNoFaces) {
  TempDir d;
  expect_load_error(d.write("points.obj", kTriangle), "no faces");
}

TEST(BadInput, GarbageBytes) {
  TempDir d;
  std::string junk;
  uint32_t x = 12345;
  for (int i = 0; i < 4096; ++i) {
    x = x * 1664525u + 1013904223u;
    junk.push_back(static_cast<char>(x >> 24));
  }
  EXPECT_THROW(load_obj(d.write("junk.obj", junk)), std::runtime_error);
}

TEST(BadInput, FaceIndexOutOfRange) {
  TempDir d;
  expect_load_error(d.write("a.obj", std::string(kTriangle) + "f 1 2 4\n"), "out of range");
  expect_load_error(d.write("b.obj", std::string(kTriangle) + "f -1 -2 -4\n"), "out of range");
  expect_load_error(d.write("c.obj", std::string(kTriangle) + "vn 0 0 1\nf 1//1 2//1 3//2\n"), "out of range");
  expect_load_error(d.write("d.obj", std::string(kTriangle) + "vt 0 0\nf 1/1 2/3 3/1\n"), "out of range");
  expect_load_error(d.write("e.obj", std::string(kTriangle) + "f 1 2 3 7\n"), "out of range");
  expect_load_error(d.write("f.obj", std::string(kTriangle) + "v 1 1 0\nf 1 2 4 3 9\n"), "out of range");
  expect_load_error(d.write("g.obj", std::string(kTriangle) + "f 0 1 2\n"), "");
  // Each named with its line: relative indices count back from their own line, others to the end.
  expect_load_error(d.write("h.obj", std::string(kTriangle) + "f -3 -2 -4\n"),
                    "face index -4 out of range, before the first position (line 4)");
  expect_load_error(d.write("i.obj", "v 0 0 0\nf -1 -2 -3\nv 1 0 0\nv 0 1 0\n"), "before the first position (line 2)");
  expect_load_error(d.write("j.obj", std::string(kTriangle) + "f 1 2 3\nf 1 2 5\nf 1 2 3\n"),
                    "face index 5 out of range, past the last position, 3 in all (line 5)");
  expect_load_error(d.write("k.obj", std::string(kTriangle) + "vn 0 0 1\nf 1//1 2//1 3//-2\n"), "before the first normal (line 5)");
  // A positive index may name a vertex of a later line.
  EXPECT_EQ(load_obj(d.write("forward.obj", "v 0 0 0\nf 1 2 3\nv 1 0 0\nv 0 1 0\n")).mesh.triangle_count(), 1u);
}

// tinyobjloader alone wraps indices past int round (4294967297 is vertex 1), reads "1.5" as 1 and
// stops a corner at a stray character; each is refused, with the corner and the line.
TEST(BadInput, MalformedOrHugeFaceIndices) {
  TempDir d;
  const std::string tri(kTriangle);
  expect_load_error(d.write("wrap.obj", tri + "f 4294967297 2 3\n"), "face index out of range in face corner '4294967297' (line 4)");
  expect_load_error(d.write("huge.obj", tri + "f 1 2 99999999999999999999\n"), "out of range");
  expect_load_error(d.write("neg.obj", tri + "f 1 2 -2147483648\n"), "out of range");
  expect_load_error(d.write("frac.obj", tri + "f 1.5 2 3\n"), "malformed index in face corner '1.5' (line 4)");
  expect_load_error(d.write("tail.obj", tri + "f 1 2 3x\n"), "malformed index");
  expect_load_error(d.write("slashes.obj", tri + "vt 0 0\nf 1/1/1/1 2/1 3/1\n"), "malformed index");
  expect_load_error(d.write("empty.obj", tri + "f 1/ 2 3\n"), "malformed index");
  // v//n, v/t and relative indices are corners too.
  const Model m = load_obj(d.write("ok.obj", tri + "vn 0 0 1\nvt 0 0\nf 1//1 2//1 -1//-1\nf 1/1 2/1 3/1\n"));
  EXPECT_EQ(m.mesh.triangle_count(), 2u);
}

// A face of fewer than 3 corners is skipped with a warning naming the first's line (tinyobjloader
// dropped it without a word); a keyword alone is a line of that kind with nothing on it; a face of
// thousands of corners is refused (its triangulation took seconds).
TEST(BadInput, ShortBareAndHugeFaces) {
  TempDir d;
  LoadWarnings lw;
  const Model m = load_obj(d.write("short.obj", std::string(kTriangle) + "f 1 2\nf\nf 1 2 3\n"), &lw);
  EXPECT_EQ(m.mesh.triangle_count(), 1u);
  const std::vector<std::string>& warnings = lw.messages;
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("2 faces with fewer than 3 corners skipped (the first at line 4)"), std::string::npos) << warnings[0];
  expect_load_error(d.write("vt.obj", std::string(kTriangle) + "vt\nf 1/1 2/1 3/1\n"), "vt with 0 numbers, fewer than 1 (line 4)");
  expect_load_error(d.write("v.obj", std::string(kTriangle) + "v\nf 1 2 3\n"), "v with 0 numbers, fewer than 3 (line 4)");
  std::string huge;
  for (int i = 0; i < 5000; ++i) {
    char line[64];
    std::snprintf(line, sizeof line, "v %.6f %.6f 0\n", std::cos(i * 0.001), std::sin(i * 0.001));
    huge += line;
  }
  huge += "f";
  for (int i = 1; i <= 5000; ++i) {
    huge += ' ';
    huge += std::to_string(i);
  }
  expect_load_error(d.write("huge.obj", huge + "\n"), "face with 5000 corners, more than 4096 (line 5001)");
}

// A coordinate must be a number whole: tinyobjloader reads "a" as 0 and "0,5" as 0.
TEST(BadInput, MalformedCoordinates) {
  TempDir d;
  expect_load_error(d.write("letters.obj", "v a b c\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "malformed coordinate 'a' (line 1)");
  expect_load_error(d.write("comma.obj", "v 0 0 0\nv 0,5 0 0\nv 0 1 0\nf 1 2 3\n"), "malformed coordinate '0,5' (line 2)");
  expect_load_error(d.write("vt.obj", std::string(kTriangle) + "vt 0.5x 0\nf 1/1 2/1 3/1\n"), "malformed coordinate");
  // Too few numbers: tinyobjloader fills in 0s, and drops a v with none (later indices then shift).
  expect_load_error(d.write("v1.obj", "v 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "v with 1 numbers, fewer than 3 (line 1)");
  expect_load_error(d.write("vn2.obj", std::string(kTriangle) + "vn 0 1\nf 1//1 2//1 3//1\n"), "vn with 2 numbers");
  expect_load_error(d.write("v0.obj", "v \nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "v with 0 numbers");
  // A comment after a face (tinyobjloader alone refuses the line).
  const Model commented = load_obj(d.write("fc.obj", std::string(kTriangle) + "f 1 2 3 # the one face\n# done\n"));
  EXPECT_EQ(commented.mesh.triangle_count(), 1u);
  // Signs, exponents, CRLF line endings, comments and a UTF-8 byte order mark are all fine.
  const Model m = load_obj(d.write("ok.obj", "\xEF\xBB\xBFv 0 0 0\r\nv +1e0 -0 0 # x\r\nv 0 1.0E+0 .0\r\nf 1 2 3\r\n"));
  EXPECT_EQ(m.mesh.triangle_count(), 1u);
}

TEST(BadInput, NegativeIndicesAreResolved) {
  TempDir d;
  const Model m = load_obj(d.write("neg.obj", std::string(kTriangle) + "f -3 -2 -1\n"));
  ASSERT_EQ(m.mesh.triangle_count(), 1u);
  EXPECT_EQ(m.mesh.positions[m.mesh.indices[1]], glm::vec3(1, 0, 0));
}

// A concave polygon is split into triangles that cover it once: their areas add up to its own
// (tinyobjloader's split of this C shape of 8 corners overlapped itself and filled the notch). A
// quad keeps tinyobjloader's split, along the shorter diagonal.
TEST(Loading, ConcaveFacesAreSplitIntoTrianglesThatCoverThemOnce) {
  TempDir d;
  const Model c = load_obj(d.write("c.obj", "v 0 0 0\nv 3 0 0\nv 3 1 0\nv 1 1 0\nv 1 2 0\nv 3 2 0\nv 3 3 0\nv 0 3 0\n"
                                            "f 1 2 3 4 5 6 7 8\n"));
  ASSERT_EQ(c.mesh.triangle_count(), 6u);
  double area = 0;
  for (std::size_t t = 0; t < 6; ++t) {
    const glm::vec3 a = c.mesh.positions[c.mesh.indices[3 * t]], b = c.mesh.positions[c.mesh.indices[3 * t + 1]],
                    e = c.mesh.positions[c.mesh.indices[3 * t + 2]];
    const double signed2 = double(b.x - a.x) * (e.y - a.y) - double(b.y - a.y) * (e.x - a.x);
    EXPECT_GT(signed2, 0) << "triangle " << t << " turns the other way or is flat";
    area += signed2 / 2;
  }
  EXPECT_DOUBLE_EQ(area, 7.0);  // the 3 x 3 square less the 2 x 1 notch
  // The quad's shorter diagonal is 1-3 (0-based): triangles (0, 1, 3) and (1, 2, 3).
  const Model q = load_obj(d.write("q.obj", "v 0 0 0\nv 4 0 0\nv 5 1 0\nv 0 1 0\nf 1 2 3 4\n"));
  ASSERT_EQ(q.mesh.triangle_count(), 2u);
  const auto x_of = [&](std::size_t k) { return q.mesh.positions[q.mesh.indices[k]].x; };
  EXPECT_EQ(x_of(0), 0.0f);
  EXPECT_EQ(x_of(1), 4.0f);
  EXPECT_EQ(x_of(2), 0.0f);  // (0, 1) of the fourth corner
  EXPECT_EQ(x_of(5), 0.0f);
}

TEST(BadInput, NonFinitePositions) {
  TempDir d;
  expect_load_error(d.write("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "line 1");
  expect_load_error(d.write("inf.obj", "v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n"), "line 2");
  expect_load_error(d.write("big.obj", "v 0 0 0\nv 1 1e999 0\nv 0 1 0\nf 1 2 3\n"), "not finite");
  expect_load_error(d.write("ninf.obj", "v 0 0 0\nv 1 0 0\nvt -Infinity 0\nv 0 1 0\nf 1 2 3\n"),
                    "non-finite coordinate '-Infinity' (line 3)");
  expect_load_error(d.write("utf16.obj", std::string("v\0 \0""0\0", 6)), "not a text file (a NUL byte on line 1");
  expect_load_error(d.write("mac.obj", "v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r"), "lines end in CR alone");
  // A word that is no number is malformed, not "non-finite" (any n or i after the keyword had been).
  expect_load_error(d.write("word.obj", "v 0 0 0 nope\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "malformed coordinate 'nope'");
}

TEST(BadInput, NonFiniteNormalsAreRecomputed) {
  TempDir d;
  LoadWarnings w;
  const Model m = load_obj(d.write("n.obj", std::string(kTriangle) + "vn 0 0 1e999\nf 1//1 2//1 3//1\n"), &w);
  EXPECT_EQ(w.messages.size(), 1u);
  for (const glm::vec3& n : m.mesh.normals) EXPECT_EQ(n, glm::vec3(0, 0, 1));
}

TEST(BadInput, NonFiniteUvsBecomeZero) {
  TempDir d;
  LoadWarnings w;
  const Model m = load_obj(d.write("uv.obj", std::string(kTriangle) + "vt 1e999 0.5\nvt 0.25 0.5\nf 1/1 2/2 3/2\n"), &w);
  ASSERT_EQ(w.messages.size(), 1u);
  EXPECT_NE(w.messages[0].find("texture coordinates"), std::string::npos);
  EXPECT_EQ(m.mesh.uvs[m.mesh.indices[0]], glm::vec2(0.0f));
  EXPECT_EQ(m.mesh.uvs[m.mesh.indices[1]], glm::vec2(0.25f, 0.5f));
}

TEST(Loading, CornersMergeAndMissingNormalsAreComputed) {
  TempDir d;
  // A unit square in the z = 0 plane, CCW from +Z; corner 1 and 3 are shared by both triangles.
  const Model m = load_obj(d.write("sq.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 1\n"
                                             "f 1/1 2/1 3/2\nf 1/1 3/2 4/1\nf 1/2 3/2 4/1\n"));
  EXPECT_EQ(m.mesh.triangle_count(), 3u);
  EXPECT_EQ(m.mesh.vertex_count(), 5u);  // (1,1) (2,1) (3,2) (4,1) (1,2)
  for (const glm::vec3& n : m.mesh.normals) EXPECT_EQ(n, glm::vec3(0, 0, 1));
  EXPECT_EQ(m.materials.size(), 1u);
}

// Normals the file gives are kept where some faces have none: those faces' vertices get computed
// ones, and only they (one face without normals had made every normal a computed one).
TEST(Loading, FileNormalsAreKeptWhereOtherFacesHaveNone) {
  TempDir d;
  const Model m = load_obj(d.write("mixed.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 2 1 0\nvn 2 0 0\n"
                                                "f 1//1 2//1 3//1\nf 4 5 6\n"));
  ASSERT_EQ(m.mesh.vertex_count(), 6u);
  int kept = 0, computed = 0;
  for (const glm::vec3& n : m.mesh.normals) {
    kept += n == glm::vec3(1, 0, 0);  // the file's, normalized
    computed += n == glm::vec3(0, 0, 1);
  }
  EXPECT_EQ(kept, 3);
  EXPECT_EQ(computed, 3);
}

// A model far from the origin for its size keeps the precision of its coordinates: they are read
// as doubles and become floats about an origin next to the model (Model::origin). As floats read
// from the file, 4,000,000.001 and 4,000,000.002 were the same number.
TEST(Loading, AModelFarFromTheOriginKeepsItsPrecision) {
  TempDir d;
  const Model m = load_obj(d.write("far.obj", "v 4000000.001 -300000 7\nv 4000000.003 -300000 7\nv 4000000.001 -299999.998 7\n"
                                              "f 1 2 3\n"));
  EXPECT_DOUBLE_EQ(m.origin.x, 4000000.002);
  EXPECT_DOUBLE_EQ(m.origin.y, -299999.999);
  ASSERT_EQ(m.mesh.vertex_count(), 3u);
  const glm::vec3 a = m.mesh.positions[0], b = m.mesh.positions[1], c = m.mesh.positions[2];
  EXPECT_NEAR(b.x - a.x, 0.002f, 1e-6f);
  EXPECT_NEAR(c.y - a.y, 0.002f, 1e-6f);
  // Near the origin the positions are the file's numbers, as floats.
  const Model near = load_obj(d.write("near.obj", std::string(kTriangle) + "f 1 2 3\n"));
  EXPECT_EQ(near.origin, glm::dvec3(0.0));
  EXPECT_EQ(near.mesh.positions[1], glm::vec3(1, 0, 0));
  // Past float's range: refused (as doubles they are finite).
  expect_load_error(d.write("huge.obj", "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n"), "vertex 2 is beyond the range of floats");
}

const std::string kTexturedQuad =
    "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl red\nf 1/1 2/2 3/3\n";

TEST(BadInput, MissingTextureFallsBackToKd) {
  TempDir d;
  d.write("m.mtl", "newmtl red\nKd 1 0 0\nmap_Kd nothere.png\n");
  LoadWarnings w;
  const Model m = load_obj(d.write("t.obj", kTexturedQuad), &w);
  ASSERT_EQ(w.messages.size(), 1u);
  EXPECT_NE(w.messages[0].find("nothere.png"), std::string::npos) << w.messages[0];
  ASSERT_EQ(m.materials.size(), 1u);
  EXPECT_EQ(m.materials[0].texture, nullptr);
  EXPECT_EQ(m.materials[0].diffuse, glm::vec3(1, 0, 0));
}

TEST(BadInput, TextureThatIsNotAnImage) {
  TempDir d;
  d.write("m.mtl", "newmtl red\nKd 0 1 0\nmap_Kd fake.png\n");
  d.write("fake.png", "this is not a png at all");
  LoadWarnings w;
  const Model m = load_obj(d.write("t.obj", kTexturedQuad), &w);
  ASSERT_EQ(w.messages.size(), 1u);
  EXPECT_NE(w.messages[0].find("fake.png"), std::string::npos);
  EXPECT_EQ(m.materials[0].texture, nullptr);
  EXPECT_EQ(m.materials[0].diffuse, glm::vec3(0, 1, 0));
  EXPECT_THROW(load_texture(d.file("fake.png")), std::runtime_error);
  EXPECT_THROW(load_texture(d.file("")), std::runtime_error);
}

TEST(BadInput, MissingMtlIsAWarning) {
  TempDir d;
  LoadWarnings w;
  const Model m = load_obj(d.write("t.obj", kTexturedQuad), &w);
  EXPECT_FALSE(w.messages.empty());
  EXPECT_LE(w.messages.size(), 9u);
  ASSERT_EQ(m.materials.size(), 1u);
  EXPECT_EQ(m.materials[0].name, "default");
  EXPECT_EQ(m.mesh.triangle_material[0], 0);
}

// What tinyobjloader misreads without a word: "Kd 0.5" is grey (it made it red), a Kd that is not
// numbers takes the default colour with a warning (it read 0s), and map_Kd's options, which
// tilerast does not apply, are a warning.
TEST(BadInput, MtlColoursAndTextureOptions) {
  TempDir d;
  // (With a byte order mark and comments: "newmtl grey # note" had been named with its comment.)
  d.write("m.mtl", "\xEF\xBB\xBFnewmtl grey # note\nKd 0.5\nnewmtl bad\nKd nan 0 0\nnewmtl xyz\nKd xyz 0.5 0.5 0.5\n"
                   "newmtl opts\nKd 0.1 0.2 0.3 # a comment\nmap_Kd -s 2 2 1 missing.png\n"
                   "newmtl texture\nmap_Kd -o 0.5 -clamp on t.png # tinyobjloader took t.png for -o's third number\n");
  const uint32_t texel = pack_rgba(10, 20, 30);
  write_png(d.file("t.png"), ImageView{&texel, 1, 1, 1});
  LoadWarnings w;
  const Model m = load_obj(d.write("m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl grey\nf 1 2 3\n"
                                            "usemtl bad\nf 1 2 3\nusemtl xyz\nf 1 2 3\nusemtl opts\nf 1 2 3\n"
                                            "usemtl texture\nf 1 2 3\n"), &w);
  ASSERT_EQ(m.materials.size(), 5u);
  EXPECT_EQ(m.materials[0].name, "grey");
  ASSERT_NE(m.materials[4].texture, nullptr);
  EXPECT_EQ(m.materials[4].texture->texel(0, 0), texel);
  EXPECT_EQ(m.materials[0].diffuse, glm::vec3(0.5f));
  EXPECT_EQ(m.materials[1].diffuse, Material{}.diffuse);
  EXPECT_EQ(m.materials[2].diffuse, Material{}.diffuse);
  EXPECT_EQ(m.materials[3].diffuse, glm::vec3(0.1f, 0.2f, 0.3f));
  std::string all;
  for (const std::string& line : w.messages) all += line + "\n";
  EXPECT_NE(all.find("line 4: Kd is not an RGB colour (Kd r [g b]); material 'bad' takes the default colour"), std::string::npos) << all;
  EXPECT_NE(all.find("line 6: Kd is not an RGB colour (Kd r [g b]); material 'xyz'"), std::string::npos) << all;
  EXPECT_NE(all.find("line 9: map_Kd's options (-s ...) are not applied"), std::string::npos) << all;
  EXPECT_NE(all.find("missing.png: file not found"), std::string::npos) << all;
}

// An option the MTL format does not have takes no value, and -o, -s and -t take numbers that are
// NaN, Inf or out of range too: the texture's name is what follows them. ("-zzz t.png" had taken
// t.png for -zzz's value, and "-s nan inf 1e999 t.png" had looked for a file of that whole name.)
TEST(BadInput, TextureOptionsTheFormatDoesNotHave) {
  TempDir d;
  d.write("m.mtl", "newmtl a\nmap_Kd -zzz t.png\nnewmtl b\nmap_Kd -s nan inf 1e999 t.png\n");
  const uint32_t texel = pack_rgba(10, 20, 30);
  write_png(d.file("t.png"), ImageView{&texel, 1, 1, 1});
  LoadWarnings w;
  const Model m = load_obj(d.write("m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 2 3\n"), &w);
  ASSERT_EQ(m.materials.size(), 2u);
  for (const Material& mat : m.materials) {
    ASSERT_NE(mat.texture, nullptr) << mat.name;
    EXPECT_EQ(mat.texture->texel(0, 0), texel);
  }
}

TEST(BadInput, ThousandMaterialsShareOneMissingTexture) {
  TempDir d;
  std::string mtl, obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n";
  for (int i = 0; i < 1000; ++i) {
    mtl += "newmtl m" + std::to_string(i) + "\nKd 0.5 0.5 0.5\nmap_Kd missing.png\n";
    obj += "usemtl m" + std::to_string(i) + "\nf 1 2 3\n";
  }
  d.write("m.mtl", mtl);
  LoadWarnings w;
  const auto start = std::chrono::steady_clock::now();
  const Model m = load_obj(d.write("t.obj", obj), &w);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
  EXPECT_EQ(w.messages.size(), 1u);
  EXPECT_EQ(m.materials.size(), 1000u);
  EXPECT_EQ(m.mesh.triangle_count(), 1000u);
  EXPECT_EQ(m.mesh.triangle_material[999], 999);
}

TEST(BadInput, ManyDifferentMissingTexturesAreSummarized) {
  TempDir d;
  std::string mtl, obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n";
  for (int i = 0; i < 100; ++i) {
    mtl += "newmtl m" + std::to_string(i) + "\nmap_Kd missing" + std::to_string(i) + ".png\n";
    obj += "usemtl m" + std::to_string(i) + "\nf 1 2 3\n";
  }
  d.write("m.mtl", mtl);
  LoadWarnings w;
  load_obj(d.write("t.obj", obj), &w);
  ASSERT_GE(w.messages.size(), 2u);
  EXPECT_LE(w.messages.size(), 10u);
  EXPECT_EQ(w.messages.back().rfind("... and ", 0), 0u) << w.messages.back();
}

TEST(Loading, TextureRelativeToMtlAndFacesWithoutMaterial) {
  TempDir d;
  const uint32_t px[4] = {pack_rgba(1, 2, 3), pack_rgba(4, 5, 6), pack_rgba(7, 8, 9), pack_rgba(10, 11, 12, 13)};
  fs::create_directories(d.file("mats/tex"));
  write_png(d.file("mats/tex/t.png"), ImageView{px, 2, 2, 2});
  d.write("mats/m.mtl", "newmtl a\nKd 1 1 1\nmap_Kd tex/t.png\n");
  LoadWarnings w;
  const Model m = load_obj(d.write("o.obj", "mtllib mats/m.mtl\n" + std::string(kTriangle) +
                                               "vt 0 0\nvt 1 0\nvt 0 1\nf 1 2 3\nusemtl a\nf 1/1 2/2 3/3\n"), &w);
  EXPECT_TRUE(w.messages.empty()) << w.messages.front();
  // A textured face without texture coordinates is drawn with the texel at (0, 0), and said to be.
  LoadWarnings bare;
  load_obj(d.write("bare.obj", "mtllib mats/m.mtl\n" + std::string(kTriangle) + "usemtl a\nf 1 2 3\nf 3 2 1\n"), &bare);
  ASSERT_EQ(bare.messages.size(), 1u);
  EXPECT_NE(bare.messages[0].find("2 faces of textured materials without texture coordinates; their corners take (0, 0)"),
            std::string::npos) << bare.messages[0];
  ASSERT_EQ(m.materials.size(), 2u);  // "a" and the default for the first face
  ASSERT_NE(m.materials[0].texture, nullptr);
  EXPECT_EQ(m.materials[0].texture->texel(1, 1), px[3]);
  EXPECT_EQ(m.materials[0].texture->texel(1, 0), px[1]);
  EXPECT_EQ(m.mesh.triangle_material[0], 1);
  EXPECT_EQ(m.mesh.triangle_material[1], 0);
  EXPECT_EQ(m.materials[1].name, "default");
}

TEST(BadInput, OversizedTextureIsRefusedBeforeDecoding) {
  TempDir d;
  const uint32_t px = pack_rgba(1, 2, 3);
  const std::string path = d.file("big.png");
  write_png(path, ImageView{&px, 1, 1, 1});
  // Patch the IHDR width (bytes 16..19, big-endian) to 100000; the header check must refuse it.
  std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
  f.seekp(16);
  const char w[4] = {0x00, 0x01, static_cast<char>(0x86), static_cast<char>(0xA0)};
  f.write(w, 4);
  f.close();
  try {
    load_texture(path);
    ADD_FAILURE() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("larger than"), std::string::npos) << e.what();
  }
  // 20000 x 20000: stb's own header check refuses it ("unknown image type"); the message is ours.
  f.open(path, std::ios::binary | std::ios::in | std::ios::out);
  f.seekp(16);
  const char side[4] = {0x00, 0x00, 0x4e, 0x20};
  f.write(side, 4);
  f.write(side, 4);
  f.close();
  try {
    load_texture(path);
    ADD_FAILURE() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("image is 20000 x 20000, larger than"), std::string::npos) << e.what();
  }
}

// Binary PGM and PPM are read as Netpbm has them: samples of one byte, or of two big-endian ones
// where the maximum value is over 255, each scaled to 0-255 by that maximum; a file cut short is
// refused. (stb had read 16-bit samples in the machine's byte order and past its buffer, a crash
// from 256 x 256 texels on; a file cut short came out of uninitialised memory, another picture each
// run; and it did not scale.)
TEST(BadInput, PgmAndPpmTexturesAreReadAsNetpbmHasThem) {
  TempDir d;
  const auto be16 = [](int v) { return std::string{static_cast<char>(v >> 8), static_cast<char>(v & 0xff)}; };
  const auto scaled = [](int v, int max) { return (v * 255 + max / 2) / max; };
  std::string pgm = "P5\n# a comment\n4 3\n65535\n";
  for (int i = 0; i < 12; ++i) pgm += be16(i * 5000 + 255);
  const Texture grey = load_texture(d.write("g.pgm", pgm));
  ASSERT_EQ(grey.width, 4);
  ASSERT_EQ(grey.height, 3);
  for (int i = 0; i < 12; ++i) {
    const int v = scaled(i * 5000 + 255, 65535);
    EXPECT_EQ(grey.texels[std::size_t(i)], pack_rgba(v, v, v, 255)) << "texel " << i;
  }
  const Texture rgb = load_texture(d.write("c.ppm", "P6 2 1 1000\n" + be16(1000) + be16(500) + be16(0) + be16(1) + be16(999) + be16(2)));
  ASSERT_EQ(rgb.texels.size(), 2u);
  EXPECT_EQ(rgb.texels[0], pack_rgba(255, scaled(500, 1000), 0, 255));
  EXPECT_EQ(rgb.texels[1], pack_rgba(scaled(1, 1000), scaled(999, 1000), scaled(2, 1000), 255));
  const Texture dim = load_texture(d.write("d.pgm", std::string("P5 2 1 15 \x0f\x07", 13)));
  EXPECT_EQ(dim.texels[0], pack_rgba(255, 255, 255, 255));
  EXPECT_EQ(dim.texels[1], pack_rgba(scaled(7, 15), scaled(7, 15), scaled(7, 15), 255));
  try {
    load_texture(d.write("cut.ppm", "P6\n4 4\n255\n" + std::string(40, 'x')));
    ADD_FAILURE() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cut short: 40 bytes of samples where 4 x 4 needs 48"), std::string::npos) << e.what();
  }
}

// An uncompressed TGA shorter than its header says is refused (stb had decoded it from memory it
// never wrote: another picture each run); a whole one loads.
TEST(BadInput, TgaCutShortIsRefused) {
  TempDir d;
  // True-colour (type 2), 2 x 2, 24 bits, bottom-up; pixels stored blue, green, red.
  std::string tga(18, '\0');
  tga[2] = 2;
  tga[12] = 2;
  tga[14] = 2;
  tga[16] = 24;
  const std::string pixels = std::string("\x03\x02\x01", 3) + "\x06\x05\x04" + "\x09\x08\x07" + "\x0c\x0b\x0a";
  const Texture whole = load_texture(d.write("whole.tga", tga + pixels));
  ASSERT_EQ(whole.texels.size(), 4u);
  EXPECT_EQ(whole.texels[0], pack_rgba(7, 8, 9, 255));  // (the top row is the file's last)
  try {
    load_texture(d.write("cut.TGA", tga + pixels.substr(0, 7)));
    ADD_FAILURE() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cut short: 25 bytes where its header needs 30"), std::string::npos) << e.what();
  }
}

// A Radiance HDR file is refused at once: Debian's stb_image loops forever on a truncated
// run-length one (CVE-2021-42715).
TEST(BadInput, HdrTexturesAreRefused) {
  TempDir d;
  const std::string path = d.write("t.hdr", std::string("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16 +X 16\n\x02\x02\x00\x10", 51));
  try {
    load_texture(path);
    ADD_FAILURE() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("a Radiance HDR image, not supported as a texture"), std::string::npos) << e.what();
  }
}

// ---- PNG ----------------------------------------------------------------------------------------

TEST(Png, RoundTrip) {
  TempDir d;
  constexpr int w = 37, h = 19, stride = 48;
  std::vector<uint32_t> pixels(stride * h, 0xdeadbeef);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      pixels[y * stride + x] = pack_rgba((x * 7) & 255, (y * 13) & 255, (x * y) & 255, 255);
    }
  }
  const std::string path = d.file("out.png");
  write_png(path, ImageView{pixels.data(), w, h, stride});
  int rw = 0, rh = 0;
  const std::vector<uint32_t> back = read_png_rgba(path, rw, rh);
  ASSERT_EQ(rw, w);
  ASSERT_EQ(rh, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) ASSERT_EQ(back[y * w + x], pixels[y * stride + x]) << x << "," << y;
  }
  EXPECT_THROW(write_png(d.file("no/such/dir/out.png"), ImageView{pixels.data(), w, h, stride}), std::runtime_error);
  EXPECT_THROW(read_png_rgba(d.file("missing.png"), rw, rh), std::runtime_error);
}

TEST(Png, Framebuffer) {
  TempDir d;
  Framebuffer fb(20, 10);
  fb.clear(pack_rgba(25, 25, 25));
  fb.color_row(3)[7] = pack_rgba(200, 100, 50);
  write_png(d.file("fb.png"), fb.view());
  int w = 0, h = 0;
  const auto back = read_png_rgba(d.file("fb.png"), w, h);
  ASSERT_EQ(w, 20);
  ASSERT_EQ(h, 10);
  EXPECT_EQ(back[3 * 20 + 7], pack_rgba(200, 100, 50));
  EXPECT_EQ(back[0], pack_rgba(25, 25, 25));
}

}  // namespace
}  // namespace tr
