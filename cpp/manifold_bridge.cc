#include "swarmcast/cpp/manifold_bridge.h"

#include <stdexcept>

#include "swarmcast/src/foundation/ffi/manifold.rs.h"

namespace swarmcast {

namespace {
std::unique_ptr<Solid> wrap(manifold::Manifold m) {
  return std::unique_ptr<Solid>(new Solid{std::move(m)});
}
}  // namespace

std::unique_ptr<Solid> solid_from_mesh(rust::Slice<const double> positions,
                                       rust::Slice<const uint32_t> triangles) {
  if (positions.size() % 3 != 0 || triangles.size() % 3 != 0)
    throw std::invalid_argument("positions and triangles must have a length divisible by 3");
  manifold::MeshGL64 mesh;
  mesh.numProp = 3;
  mesh.vertProperties.assign(positions.begin(), positions.end());
  mesh.triVerts.assign(triangles.begin(), triangles.end());
  return wrap(manifold::Manifold(mesh));
}

std::unique_ptr<Solid> solid_empty() { return wrap(manifold::Manifold()); }

std::unique_ptr<Solid> solid_extrude(rust::Slice<const double> xy, rust::Slice<const uint32_t> loop_lengths,
                                     double height, uint32_t divisions, double twist_degrees,
                                     double scale_top_x, double scale_top_y) {
  manifold::Polygons polygons;
  size_t at = 0;
  for (uint32_t n : loop_lengths) {
    if (2 * (at + n) > xy.size()) throw std::invalid_argument("loop lengths exceed the points given");
    manifold::SimplePolygon loop;
    for (uint32_t i = 0; i < n; ++i, ++at) loop.push_back({xy[2 * at], xy[2 * at + 1]});
    polygons.push_back(std::move(loop));
  }
  return wrap(manifold::Manifold::Extrude(polygons, height, static_cast<int>(divisions), twist_degrees,
                                          manifold::vec2(scale_top_x, scale_top_y)));
}
std::unique_ptr<Solid> solid_clone(const Solid& s) { return wrap(s.m); }
int32_t solid_status(const Solid& s) { return static_cast<int32_t>(s.m.Status()); }
bool solid_is_empty(const Solid& s) { return s.m.IsEmpty(); }
double solid_volume(const Solid& s) { return s.m.Volume(); }
double solid_surface_area(const Solid& s) { return s.m.SurfaceArea(); }
int32_t solid_genus(const Solid& s) { return s.m.Genus(); }
size_t solid_num_triangles(const Solid& s) { return s.m.NumTri(); }
size_t solid_num_components(const Solid& s) { return s.m.Decompose().size(); }
std::unique_ptr<SolidList> solid_decompose(const Solid& s) {
  return std::unique_ptr<SolidList>(new SolidList{s.m.Decompose()});
}
size_t solid_list_len(const SolidList& list) { return list.items.size(); }
std::unique_ptr<Solid> solid_list_get(const SolidList& list, size_t i) {
  if (i >= list.items.size()) throw std::out_of_range("component index out of range");
  return wrap(list.items[i]);
}

std::unique_ptr<Solid> solid_boolean(const Solid& a, const Solid& b, int32_t op) {
  manifold::OpType type;
  switch (op) {
    case 0: type = manifold::OpType::Add; break;
    case 1: type = manifold::OpType::Subtract; break;
    case 2: type = manifold::OpType::Intersect; break;
    default: throw std::invalid_argument("unknown boolean op");
  }
  return wrap(a.m.Boolean(b.m, type));
}

std::unique_ptr<Solid> solid_transform(const Solid& s, rust::Slice<const double> affine) {
  if (affine.size() != 12) throw std::invalid_argument("affine must have 12 entries");
  manifold::mat3x4 m;  // column-major: m[col][row]
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 4; ++col) m[col][row] = affine[row * 4 + col];
  return wrap(s.m.Transform(m));
}

std::unique_ptr<Solid> solid_hull(const Solid& s) { return wrap(s.m.Hull()); }

std::unique_ptr<Solid> solid_hull_of_points(rust::Slice<const double> positions) {
  if (positions.size() % 3 != 0) throw std::invalid_argument("positions must have a length divisible by 3");
  std::vector<manifold::vec3> points;
  points.reserve(positions.size() / 3);
  for (size_t i = 0; i < positions.size(); i += 3)
    points.push_back({positions[i], positions[i + 1], positions[i + 2]});
  return wrap(manifold::Manifold::Hull(points));
}

void solid_to_mesh(const Solid& s, rust::Vec<double>& positions, rust::Vec<uint32_t>& triangles) {
  const manifold::MeshGL64 mesh = s.m.GetMeshGL64();
  positions.reserve(mesh.NumVert() * 3);
  for (size_t v = 0; v < mesh.NumVert(); ++v)
    for (size_t k = 0; k < 3; ++k) positions.push_back(mesh.vertProperties[v * mesh.numProp + k]);
  triangles.reserve(mesh.triVerts.size());
  for (uint64_t i : mesh.triVerts) triangles.push_back(static_cast<uint32_t>(i));
}

void solid_slice(const Solid& s, double z, rust::Vec<double>& xy, rust::Vec<uint32_t>& loop_lengths) {
  const manifold::Polygons polygons = s.m.Slice(z);
  for (const auto& loop : polygons) {
    loop_lengths.push_back(static_cast<uint32_t>(loop.size()));
    for (const auto& p : loop) {
      xy.push_back(p.x);
      xy.push_back(p.y);
    }
  }
}

}  // namespace swarmcast
