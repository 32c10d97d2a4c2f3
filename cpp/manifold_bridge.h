// Translation layer between swarmcast (Rust) and Manifold 4.
// No geometry logic lives here: each function forwards to one Manifold call,
// copying flat slices in and out. See src/foundation/ffi/manifold.rs for the Rust side.
#pragma once

#include <cstdint>
#include <memory>

#include <manifold/manifold.h>

#include "rust/cxx.h"
#include "swarmcast/cpp/bridge_result.h"

namespace swarmcast {

// An exact solid. Owns one manifold::Manifold.
struct Solid {
  manifold::Manifold m;
};

// The pieces of a solid, each with the voids it encloses.
struct SolidList {
  std::vector<manifold::Manifold> items;
};


std::unique_ptr<Solid> solid_from_mesh(rust::Slice<const double> positions,
                                       rust::Slice<const uint32_t> triangles);
std::unique_ptr<Solid> solid_empty();
// Extrudes polygons (all points as x, y pairs in `xy`, `loop_lengths` points
// per loop; holes wind clockwise) along +z, with twist and top scale.
std::unique_ptr<Solid> solid_extrude(rust::Slice<const double> xy, rust::Slice<const uint32_t> loop_lengths,
                                     double height, uint32_t divisions, double twist_degrees,
                                     double scale_top_x, double scale_top_y);
std::unique_ptr<Solid> solid_clone(const Solid& s);
int32_t solid_status(const Solid& s);
bool solid_is_empty(const Solid& s);
double solid_volume(const Solid& s);
double solid_surface_area(const Solid& s);
int32_t solid_genus(const Solid& s);
size_t solid_num_triangles(const Solid& s);
size_t solid_num_components(const Solid& s);
std::unique_ptr<SolidList> solid_decompose(const Solid& s);
size_t solid_list_len(const SolidList& list);
std::unique_ptr<Solid> solid_list_get(const SolidList& list, size_t i);
// op: 0 = union, 1 = difference (a - b), 2 = intersection.
std::unique_ptr<Solid> solid_boolean(const Solid& a, const Solid& b, int32_t op);
// `affine` is a row-major 3x4 matrix [R | t].
std::unique_ptr<Solid> solid_transform(const Solid& s, rust::Slice<const double> affine);
std::unique_ptr<Solid> solid_hull(const Solid& s);
// Convex hull of points given as x, y, z triples.
std::unique_ptr<Solid> solid_hull_of_points(rust::Slice<const double> positions);
void solid_to_mesh(const Solid& s, rust::Vec<double>& positions, rust::Vec<uint32_t>& triangles);
// Planar section at height z: `xy` gets all points as (x, y) pairs,
// `loop_lengths` the point count of each closed loop, in order.
void solid_slice(const Solid& s, double z, rust::Vec<double>& xy, rust::Vec<uint32_t>& loop_lengths);

}  // namespace swarmcast
