#include "pipeline/primitive_stage.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "pipeline/shade_scalar.h"

namespace tr {
namespace {

// Sign of det[x y w] of the three clip-space vertices: the facing of a triangle even when some of
// its vertices are behind the eye (positive = counter-clockwise = front, as the y-up NDC area).
double homogeneous_orientation(const glm::dvec4& a, const glm::dvec4& b, const glm::dvec4& c) {
  const double ax = a.x, ay = a.y, aw = a.w, bx = b.x, by = b.y, bw = b.w, cx = c.x, cy = c.y, cw = c.w;
  return ax * (by * cw - bw * cy) - ay * (bx * cw - bw * cx) + aw * (bx * cy - by * cx);
}

// The first tests of every triangle, from its vertices' outcodes and snapped positions, in the
// order their outcomes are counted: one vertex invalid, all outside one plane of the view volume,
// to be clipped, then (for the others) zero area and facing.
enum class EarlyFate : uint8_t { Invalid, Outside, Clip, Degenerate, BackFace, Setup };

struct EarlyTests {
  const uint32_t* outcodes;
  const ProjectedVertex* screen;
  uint32_t vertices;  // the vertex count: an index from it on makes the triangle invalid
  bool cull_back, cull_front;
  uint64_t invalid = 0, outside = 0, degenerate = 0, backface = 0;  // the rejected, counted

  // Twice the signed area of the snapped triangle (setup_triangle takes it as given).
  int64_t area2(uint32_t i0, uint32_t i1, uint32_t i2) const {
    const ProjectedVertex &s0 = screen[i0], &s1 = screen[i1], &s2 = screen[i2];
    return (int64_t(s1.x) - s0.x) * (int64_t(s2.y) - s0.y) - (int64_t(s2.x) - s0.x) * (int64_t(s1.y) - s0.y);
  }

  // For Setup, `area2` is the signed area.
  EarlyFate test(uint32_t i0, uint32_t i1, uint32_t i2, uint32_t& any_out, int64_t& area2) {
    // An index past the vertices (a mesh built by hand): invalid. A branch, not a clamp of each
    // index, so that the loads need not wait for it (clamping cost the scalar pass 16-22%).
    if ((i0 >= vertices) | (i1 >= vertices) | (i2 >= vertices)) return ++invalid, EarlyFate::Invalid;
    const uint32_t c0 = outcodes[i0], c1 = outcodes[i1], c2 = outcodes[i2];
    any_out = c0 | c1 | c2;
    if (any_out & kVertexInvalid) return ++invalid, EarlyFate::Invalid;
    if (c0 & c1 & c2 & kOutView) return ++outside, EarlyFate::Outside;
    if (any_out & kOutClip) return EarlyFate::Clip;
    // Most rejected triangles are back faces: decided from the snapped vertices before anything
    // is copied or reserved.
    area2 = this->area2(i0, i1, i2);
    if (area2 == 0) return ++degenerate, EarlyFate::Degenerate;
    if ((cull_back && area2 > 0) || (cull_front && area2 < 0)) return ++backface, EarlyFate::BackFace;
    return EarlyFate::Setup;
  }

  void add(const EarlyCounts& c) {  // what a band_cull kernel counted
    invalid += c.invalid;
    outside += c.outside;
    degenerate += c.degenerate;
    backface += c.backface;
  }

  void add_to(FrameStats& st) const {
    st.dropped_invalid += invalid;
    st.culled_outside += outside;
    st.dropped_degenerate += degenerate;
    st.culled_backface += backface;
  }
};

// The early tests over p's vertices with p's cull mode.
EarlyTests early_tests_of(const PrimitiveStageParams& p) {
  return {p.vertices->outcode.data(), p.vertices->screen.data(), static_cast<uint32_t>(p.vertices->size()),
          p.setup.cull == CullMode::Back, p.setup.cull == CullMode::Front};
}

struct Emitter {
  const PrimitiveStageParams& p;
  PrimitiveOutput& out;
  BinStats bin_stats;
  uint32_t triangle_bytes;
  bool counted = true;  // false: another band counts this triangle (banded frames)

  // Returns true when the triangle reached the raster stage. In wireframe, `edges` says which of its
  // edges (bit i: v[i] -> v[i + 1]) are drawn: a clipped triangle's pieces draw only what is left
  // of the triangle's own edges, not the fan's diagonals or the cuts along the clip planes.
  bool emit(const SetupInput& in, const SetupParams& sp, SetupResult& result, unsigned edges = 7) {
    if (p.wireframe) {
      const int64_t area2 = signed_area2(std::array<int32_t, 3>{in.v[0].x, in.v[1].x, in.v[2].x}.data(),
                                         std::array<int32_t, 3>{in.v[0].y, in.v[1].y, in.v[2].y}.data());
      const bool front = area2 < 0;
      if (area2 == 0) return result = SetupResult::Degenerate, false;
      if ((sp.cull == CullMode::Back && !front) || (sp.cull == CullMode::Front && front)) return result = SetupResult::Backface, false;
      for (int i = 0; i < 3; ++i) {
        if (!(edges & (1u << i))) continue;
        const ProjectedVertex& a = in.v[i];
        const ProjectedVertex& b = in.v[(i + 1) % 3];
        out.lines->push_back({a.x, a.y, b.x, b.y});
        ++out.stats->lines_drawn;
      }
      result = SetupResult::Ok;
      return true;
    }
    ScreenTriangle* t = out.bins->reserve(triangle_bytes);
    result = setup_triangle(in, sp, t);
    if (result != SetupResult::Ok) return false;
    const uint32_t ref = out.bins->commit(triangle_bytes);
    out.bins->bin(*t, ref, *p.grid, bin_stats, p.band);
    if (counted) ++out.stats->screen_triangles;
    return true;
  }

  // Unclipped triangles waiting to be set up four at a time (p.setup_quad), in submission order:
  // a triangle to be clipped flushes them first, and so does the end of the stage.
  SetupQuad quad;
  SetupQuadSource quad_source;
  int quad_count = 0;
  bool quad_counted[kQuadLanes] = {};

  void queue(uint32_t i0, uint32_t i1, uint32_t i2, uint16_t draw) {
    quad.vertex[0][quad_count] = i0;
    quad.vertex[1][quad_count] = i1;
    quad.vertex[2][quad_count] = i2;
    quad.draw[quad_count] = draw;
    quad_counted[quad_count] = counted;
    if (++quad_count == kQuadLanes) flush();
  }

  // What emit does for each queued triangle after its setup (they have passed its facing test).
  void flush() {
    if (quad_count == 0) return;
    for (int l = quad_count; l < kQuadLanes; ++l) {
      for (int i = 0; i < 3; ++i) quad.vertex[i][l] = quad.vertex[i][0];
      quad.draw[l] = quad.draw[0];
    }
    std::byte* at = reinterpret_cast<std::byte*>(out.bins->reserve(kQuadLanes * triangle_bytes));
    const unsigned kept = p.setup_quad(quad_source, quad, at, triangle_bytes);
    FrameStats& st = *out.stats;
    for (int l = 0; l < quad_count; ++l) {
      const bool drawn = (kept >> l & 1u) != 0;
      if (drawn) {  // the next kept triangle (the setup wrote them one after another)
        const ScreenTriangle& t = *reinterpret_cast<const ScreenTriangle*>(at);
        const uint32_t ref = out.bins->commit(triangle_bytes);
        out.bins->bin(t, ref, *p.grid, bin_stats, p.band);
        at += triangle_bytes;
        if (quad_counted[l]) ++st.screen_triangles;
      }
      if (quad_counted[l]) {
        if (drawn) ++st.drawn;
        else ++st.dropped_empty;
      }
    }
    quad_count = 0;
  }
};

// run_primitive_stage; Quads: unclipped triangles are set up four at a time. (A loop of its own for
// each: sharing one, the per-triangle path ran 1-3% slower, its loop carrying the other's state.)
template <bool Quads>
void primitive_loop(const PrimitiveStageParams& p, std::size_t tri_begin, std::size_t tri_end, PrimitiveOutput& out) {
  const Mesh& mesh = *p.mesh;
  const VertexBuffer& vb = *p.vertices;
  FrameStats& st = *out.stats;
  const int nvar = p.layout.count;
  Emitter em{p, out, {}, arena_triangle_bytes(p)};
  SetupParams sp = p.setup;
  float flat_k[3];
  if (p.flat_lighting) sp.constant = flat_k;
  ClipVertex poly[kMaxClipVertices];
  ProjectedVertex projected[kMaxClipVertices];

  // The loop runs once per triangle and most leave it within a few instructions (back faces,
  // off-screen): raw pointers and the counters in locals keep that path short. (A banded frame's
  // lists hold triangles that have passed these tests, each marked for setup or for clipping.)
  const uint32_t* indices = mesh.indices.data();
  const ProjectedVertex* screen = vb.screen.data();
  const uint16_t* tri_material = p.material_count > 1 && !mesh.triangle_material.empty() ? mesh.triangle_material.data() : nullptr;
  sp.draw = p.draw_of_material[0];
  EarlyTests early = early_tests_of(p);
  const bool band_zero = p.band.index == 0;
  const uint32_t* listed = p.listed;
  if constexpr (Quads) em.quad_source = {screen, vb.var.data(), nvar, p.setup.perspective, p.setup.viewport};

  for (std::size_t entry = tri_begin; entry < tri_end; ++entry) {
    const std::size_t tri = listed ? (listed[entry] & kListedIndex) : entry;
    const uint32_t i0 = indices[3 * tri], i1 = indices[3 * tri + 1], i2 = indices[3 * tri + 2];
    uint32_t any_out = 0;
    int64_t area2 = 0;
    EarlyFate fate;
    if (!listed) {
      fate = early.test(i0, i1, i2, any_out, area2);
      if (fate != EarlyFate::Clip && fate != EarlyFate::Setup) continue;
    } else if (listed[entry] & kListedClip) {
      fate = EarlyFate::Clip;
      any_out = vb.outcode[i0] | vb.outcode[i1] | vb.outcode[i2];
    } else {
      fate = EarlyFate::Setup;
      area2 = early.area2(i0, i1, i2);
    }
    if (tri_material) {
      const uint16_t mat = tri_material[tri];
      sp.draw = p.draw_of_material[mat < p.material_count ? mat : 0];
    }
    // Flat shading: the face's lighting from its world-space normal, once culling has passed.
    auto light_face = [&] {
      if (!p.flat_lighting) return;
      const glm::vec3 &w0 = vb.world[i0], &w1 = vb.world[i1], &w2 = vb.world[i2];
      const glm::vec3 n = p.mirrored ? glm::cross(w2 - w0, w1 - w0) : glm::cross(w1 - w0, w2 - w0);
      const glm::vec3 centroid = (w0 + w1 + w2) / 3.0f;
      const float nn[3] = {n.x, n.y, n.z}, pc[3] = {centroid.x, centroid.y, centroid.z};
      ref::light_factor(*p.flat_lighting, nn, pc, p.point_lights, flat_k);
    };

    SetupResult result;
    if (fate == EarlyFate::Setup) {
      if (listed) em.counted = (listed[entry] & kListedCounted) != 0;
      if constexpr (Quads) {
        em.queue(i0, i1, i2, sp.draw);
        continue;
      }
      const ProjectedVertex &s0 = screen[i0], &s1 = screen[i1], &s2 = screen[i2];
      light_face();
      const SetupInput in{{s0, s1, s2}, {vb.varyings(i0), vb.varyings(i1), vb.varyings(i2)}, area2};
      const bool drawn = em.emit(in, sp, result);
      if (!em.counted) continue;
      if (drawn) {
        ++st.drawn;
      } else if (result == SetupResult::Backface) {
        ++st.culled_backface;
      } else if (result == SetupResult::Degenerate) {
        ++st.dropped_degenerate;
      } else {
        ++st.dropped_empty;
      }
      continue;
    }

    // Clipping. Facing comes from the clip-space vertices (valid with vertices behind the eye);
    // pieces whose snapped area disagrees with it are slivers and are dropped as degenerate (when
    // culling: with CullMode::None they are drawn as they are).
    // (In a banded frame every band clips the triangle and bins its pieces to its own rows; band
    // 0 counts it.)
    if constexpr (Quads) em.flush();
    em.counted = band_zero;
    auto count = [&](uint64_t& counter) { counter += band_zero ? 1 : 0; };
    count(st.clipped);
    const glm::vec4 k0 = clip_position(p.mvp, mesh.positions[i0]), k1 = clip_position(p.mvp, mesh.positions[i1]),
                    k2 = clip_position(p.mvp, mesh.positions[i2]);
    // And in doubles, for the facing and the cuts (clip.h).
    const glm::dmat4 mvp(p.mvp);
    const glm::dvec4 exact[3] = {mvp * glm::dvec4(glm::dvec3(mesh.positions[i0]), 1.0),
                                 mvp * glm::dvec4(glm::dvec3(mesh.positions[i1]), 1.0),
                                 mvp * glm::dvec4(glm::dvec3(mesh.positions[i2]), 1.0)};
    const double orient = homogeneous_orientation(exact[0], exact[1], exact[2]);
    if (orient == 0.0 || !std::isfinite(orient)) {
      count(st.dropped_degenerate);
      continue;
    }
    const bool front = orient > 0.0;
    if ((sp.cull == CullMode::Back && !front) || (sp.cull == CullMode::Front && front)) {
      count(st.culled_backface);
      continue;
    }
    light_face();
    SetupParams piece = sp;
    piece.cull = sp.cull == CullMode::None ? CullMode::None : (front ? CullMode::Back : CullMode::Front);
    ClipVertex a, b, c;
    a.pos = k0;
    b.pos = k1;
    c.pos = k2;
    for (int k = 0; k < nvar; ++k) {
      a.var[k] = vb.varyings(i0)[k];
      b.var[k] = vb.varyings(i1)[k];
      c.var[k] = vb.varyings(i2)[k];
    }
    bool original[kMaxClipVertices];
    const int n = clip_triangle(a, b, c, any_out & kOutClip, p.guard, nvar, poly, original, exact);
    bool projected_ok = true;
    for (int k = 0; k < n; ++k) {
      projected[k] = project_vertex(poly[k].pos, p.setup.viewport, p.setup.perspective);
      projected_ok = projected_ok && projection_in_range(projected[k]);
    }
    if (!projected_ok) {  // a degenerate projection (w = 0 on the clip volume's edge): nothing to draw
      count(st.dropped_invalid);
      continue;
    }
    bool any = false, any_empty = false;
    for (int k = 1; k + 1 < n; ++k) {
      const SetupInput in{{projected[0], projected[k], projected[k + 1]}, {poly[0].var, poly[k].var, poly[k + 1].var}};
      const unsigned edges = (k == 1 && original[0] ? 1u : 0u) | (original[k] ? 2u : 0u) | (k + 2 == n && original[n - 1] ? 4u : 0u);
      if (em.emit(in, piece, result, edges)) any = true;
      else if (result == SetupResult::Empty) any_empty = true;
    }
    if (any) count(st.drawn);
    else if (n == 0) count(st.culled_outside);
    else if (any_empty) count(st.dropped_empty);
    else count(st.dropped_degenerate);
  }
  if constexpr (Quads) em.flush();
  if (!listed) {  // (over a banded frame's lists cull_for_bands has counted these)
    st.triangles_submitted += tri_end - tri_begin;
    early.add_to(st);
  }
  st.bin_entries += em.bin_stats.entries;
  st.full_tile_entries += em.bin_stats.full_tiles;
}

// The band_cull kernel's input for p's triangles, with `bands` bands dealt by band_of_row.
BandCullInput band_cull_input(const PrimitiveStageParams& p, const EarlyTests& early, const int32_t* band_of_row, int bands) {
  return {p.mesh->indices.data(), early.outcodes, early.screen, early.vertices, band_of_row, p.grid->tiles_y, p.setup.viewport.height,
          p.grid->shift, bands, early.cull_back, early.cull_front};
}

// The triangles [tri_begin, tri_end) of an unbanded frame that pass the early tests, listed at
// `listed` as cull_for_bands lists them for one band (kListedCounted, and kListedClip for those
// to clip), sixteen at a time by p.band_cull; returns how many. `listed` has room for the
// triangles and 16 more.
std::size_t list_passing(const PrimitiveStageParams& p, std::size_t tri_begin, std::size_t tri_end, uint32_t* listed,
                         EarlyTests& early) {
  const BandCullInput in = band_cull_input(p, early, nullptr, 1);
  EarlyCounts counts;
  unsigned count = 0;
  std::size_t n = 0, tri = tri_begin;
  for (; tri + kBandCullLanes <= tri_end; tri += kBandCullLanes) {
    // (One band: the kernel never declines, and writes 16 entries at listed + n.)
    uint32_t* const out = listed + n;
    p.band_cull(in, tri, &out, &count, counts);
    n += count;
  }
  early.add(counts);
  const uint32_t* indices = p.mesh->indices.data();
  for (; tri < tri_end; ++tri) {
    uint32_t any_out = 0;
    int64_t area2 = 0;
    const EarlyFate fate = early.test(indices[3 * tri], indices[3 * tri + 1], indices[3 * tri + 2], any_out, area2);
    if (fate == EarlyFate::Setup || fate == EarlyFate::Clip)
      listed[n++] = static_cast<uint32_t>(tri) | kListedCounted | (fate == EarlyFate::Clip ? kListedClip : 0u);
  }
  return n;
}

}  // namespace

void run_primitive_stage(const PrimitiveStageParams& p, std::size_t tri_begin, std::size_t tri_end, PrimitiveOutput& out) {
  // Four at a time where a kernel is given and the stage has nothing to add per triangle (flat
  // lighting's constant plane, wireframe edges), and the varyings' indices fit its 32-bit lanes.
  const VertexBuffer& vb = *p.vertices;
  const bool quads = p.setup_quad && !p.flat_lighting && !p.wireframe && vb.var_count == p.layout.count &&
                     vb.var.size() < (std::size_t{1} << 31);
  if (!quads) {
    primitive_loop<false>(p, tri_begin, tri_end, out);
  } else if (!p.band_cull || p.listed || p.band.count != 1) {
    primitive_loop<true>(p, tri_begin, tri_end, out);
  } else {
    // The early tests sixteen at a time first (the band_cull kernel on one band), a block of
    // triangles at a time, then the stage over the block's list. One thread, avx512:
    // Stage/setup_bin/bunny/quad:avx512 0.99 -> 0.85 ms, sphere 10.0 -> 9.5; frames: bunny-1080p
    // 2.43 -> 2.28, sphere-1m 15.98 -> 15.57 (two threads 9.39 -> 9.10).
    constexpr std::size_t kBlock = 1024;
    uint32_t listed[kBlock + kBandCullLanes];
    EarlyTests early = early_tests_of(p);
    PrimitiveStageParams over_list = p;
    over_list.listed = listed;
    for (std::size_t block = tri_begin; block < tri_end; block += kBlock) {
      const std::size_t n = list_passing(p, block, std::min(tri_end, block + kBlock), listed, early);
      primitive_loop<true>(over_list, 0, n, out);
    }
    out.stats->triangles_submitted += tri_end - tri_begin;
    early.add_to(*out.stats);
  }
}

namespace {

// cull_for_bands one triangle at a time, over [tri_begin, tri_end). (A loop of its own: as a
// lambda called per triangle, Stage/cull_bands/bunny/scalar took 696 us instead of 354.)
void cull_listing(const PrimitiveStageParams& p, std::size_t tri_begin, std::size_t tri_end, BandList* lists,
                  EarlyTests& early) {
  const uint32_t* indices = p.mesh->indices.data();
  const ProjectedVertex* screen = p.vertices->screen.data();
  const int height = p.setup.viewport.height, shift = p.grid->shift;
  const int bands = p.band.count;
  for (std::size_t tri = tri_begin; tri < tri_end; ++tri) {
    const uint32_t i0 = indices[3 * tri], i1 = indices[3 * tri + 1], i2 = indices[3 * tri + 2];
    const uint32_t index = static_cast<uint32_t>(tri);
    uint32_t any_out = 0;
    int64_t area2 = 0;
    const EarlyFate fate = early.test(i0, i1, i2, any_out, area2);
    if (fate == EarlyFate::Clip) {  // every band clips it (band 0 counts it)
      for (int b = 0; b < bands; ++b) lists[b].push_back(index | kListedClip | (b == 0 ? kListedCounted : 0u));
      continue;
    }
    if (fate != EarlyFate::Setup) continue;
    // The tile rows of the pixel rows [row0, row1) setup will give the triangle (its bounding box
    // clamped to the frame). The band of the first counts it; when the rows are empty it comes out
    // of setup empty, counted there.
    const ProjectedVertex &s0 = screen[i0], &s1 = screen[i1], &s2 = screen[i2];
    const int64_t min_y = std::min({s0.y, s1.y, s2.y}), max_y = std::max({s0.y, s1.y, s2.y});
    const int row0 = std::max(first_centre_at_or_after(min_y), 0), row1 = std::min(first_centre_at_or_after(max_y), height);
    const int tr0 = std::min(row0, height - 1) >> shift, tr1 = row0 < row1 ? (row1 - 1) >> shift : tr0;
    lists[p.band.band_of(tr0)].push_back(index | kListedCounted);
    // Then once to each other band any of its rows has (a band's list ends with this triangle once
    // it has it), until every band has it: rows may be dealt in any pattern (BandRows).
    int listed = 1;
    for (int r = tr0 + 1; r <= tr1 && listed < bands; ++r) {
      BandList& list = lists[p.band.band_of(r)];
      if (!list.empty() && (list.back() & kListedIndex) == index) continue;
      list.push_back(index);
      ++listed;
    }
  }
}

}  // namespace

void cull_for_bands(const PrimitiveStageParams& p, std::size_t tri_begin, std::size_t tri_end, BandList* lists,
                    FrameStats& st) {
  EarlyTests early = early_tests_of(p);
  const int bands = p.band.count, rows = p.grid->tiles_y;
  for (int b = 0; b < bands; ++b) lists[b].make_room(lists[b].size() + (tri_end - tri_begin));
  std::size_t tri = tri_begin;
  // Sixteen at a time where the backend has the kernel (band_cull.h), a group it declines one at a
  // time. Stage/cull_bands/bunny: 354 us one at a time, 195 us sixteen (one thread, the whole
  // model); 186 since the kernel writes to the lists' ends (BandList).
  if (p.band_cull && bands <= kBandCullMaxBands && rows <= kBandCullMaxRows) {
    int32_t band_of_row[kBandCullMaxRows];
    for (int r = 0; r < std::max(rows, 32); ++r) band_of_row[r] = r < rows ? p.band.band_of(r) : 0;
    const BandCullInput in = band_cull_input(p, early, band_of_row, bands);
    EarlyCounts counts;
    uint32_t* group[kBandCullMaxBands];
    unsigned group_count[kBandCullMaxBands];
    for (; tri + kBandCullLanes <= tri_end; tri += kBandCullLanes) {
      for (int b = 0; b < bands; ++b) group[b] = lists[b].end();
      if (p.band_cull(in, tri, group, group_count, counts)) {
        for (int b = 0; b < bands; ++b) lists[b].grew(group_count[b]);
      } else {
        cull_listing(p, tri, tri + kBandCullLanes, lists, early);
      }
    }
    early.add(counts);
  }
  cull_listing(p, tri, tri_end, lists, early);
  st.triangles_submitted += tri_end - tri_begin;
  early.add_to(st);
}

}  // namespace tr
