// Translation layer between swarmcast (Rust) and OpenVDB 10.
// Bulk calls only: every function takes or returns slices of many voxels, so a
// hot loop never crosses the language boundary once per voxel. No geometry
// logic lives here. See src/foundation/ffi/vdb.rs for the Rust side.
//
// Index-to-world transforms cross as 12 doubles, a row-major 3x4 matrix
// [A | t] with world = A * ijk + t (A = rotation * voxel size).
#pragma once

#include <cstdint>
#include <memory>

#include <openvdb/openvdb.h>

#include "rust/cxx.h"
#include "swarmcast/cpp/bridge_result.h"

namespace swarmcast {

// Occupancy: active voxels are material.
struct BoolGrid {
  openvdb::BoolGrid::Ptr grid;
};
// Cluster ids, background -1.
struct Int32Grid {
  openvdb::Int32Grid::Ptr grid;
};
// Deflection and other scalar fields, background 0.
struct FloatGrid {
  openvdb::FloatGrid::Ptr grid;
};
// A set of named grids read from or about to be written to one .vdb file.
struct VdbFile {
  openvdb::GridPtrVec grids;
};

#define SWARMCAST_VDB_GRID_DECL(Name, RustValue)                                              \
  std::unique_ptr<Name> Name##_new(RustValue background, rust::Slice<const double> affine);   \
  std::unique_ptr<Name> Name##_clone(const Name& g);                                          \
  void Name##_set(Name& g, rust::Slice<const int32_t> ijk, rust::Slice<const RustValue> values); \
  void Name##_deactivate(Name& g, rust::Slice<const int32_t> ijk);                             \
  void Name##_get(const Name& g, rust::Slice<const int32_t> ijk, rust::Slice<RustValue> values, \
                  rust::Slice<uint8_t> active);                                                \
  size_t Name##_active_count(const Name& g);                                                   \
  size_t Name##_leaf_count(const Name& g);                                                     \
  void Name##_active(const Name& g, rust::Vec<int32_t>& ijk, rust::Vec<RustValue>& values,     \
                     rust::Vec<uint32_t>& leaf_starts);                                        \
  RustValue Name##_background(const Name& g);                                                  \
  void Name##_affine(const Name& g, rust::Slice<double> affine);                               \
  void Name##_add_to(const Name& g, VdbFile& file, rust::Str name);                            \
  std::unique_ptr<Name> Name##_from_file(const VdbFile& file, rust::Str name);

SWARMCAST_VDB_GRID_DECL(BoolGrid, uint8_t)
SWARMCAST_VDB_GRID_DECL(Int32Grid, int32_t)
SWARMCAST_VDB_GRID_DECL(FloatGrid, float)

std::unique_ptr<VdbFile> vdb_file_new();
void vdb_file_write(const VdbFile& file, rust::Str path);
std::unique_ptr<VdbFile> vdb_file_read(rust::Str path);
rust::Vec<rust::String> vdb_file_grid_names(const VdbFile& file);
rust::String vdb_file_grid_type(const VdbFile& file, rust::Str name);
rust::String vdb_library_version();

// Level-set tools (cpp/vdb_tools.cc, a translation unit of its own because
// these headers are the slow ones). Points cross as x,y,z world coordinates,
// triangles and quads as vertex indices.
std::unique_ptr<FloatGrid> mesh_to_level_set(rust::Slice<const double> affine, rust::Slice<const double> points,
                                             rust::Slice<const uint32_t> triangles, float half_width);
std::unique_ptr<BoolGrid> sdf_interior_mask(const FloatGrid& level_set, double isovalue);
std::unique_ptr<FloatGrid> topology_to_level_set(const BoolGrid& mask, int32_t half_width, int32_t closing_steps,
                                                 int32_t dilation, int32_t smoothing_steps);
std::unique_ptr<FloatGrid> resample_level_set(const FloatGrid& level_set, rust::Slice<const double> affine,
                                              float half_width);
void volume_to_mesh(const FloatGrid& grid, double isovalue, double adaptivity, rust::Vec<double>& points,
                    rust::Vec<uint32_t>& triangles, rust::Vec<uint32_t>& quads);
// volume_to_mesh with the adaptivity multiplied, voxel by voxel, by `weights`
// (openvdb::tools::VolumeToMesh::setSpatialAdaptivity; 0 keeps a voxel's polygon).
void volume_to_mesh_weighted(const FloatGrid& grid, const FloatGrid& weights, double isovalue, double adaptivity,
                             rust::Vec<double>& points, rust::Vec<uint32_t>& triangles, rust::Vec<uint32_t>& quads);

namespace detail {
openvdb::math::Transform::Ptr transform_from_affine(rust::Slice<const double> affine);
}

}  // namespace swarmcast
