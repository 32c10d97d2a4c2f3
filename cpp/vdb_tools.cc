// OpenVDB level-set tools behind the bridge: mesh → level set, level set →
// interior mask, voxel topology → smoothed level set, resampling, and level
// set → mesh. Each function translates its arguments and calls one tool; the
// loops only copy arrays. Declared in vdb_bridge.h.
#include <stdexcept>
#include <vector>

#include <openvdb/tools/GridTransformer.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/TopologyToLevelSet.h>
#include <openvdb/tools/VolumeToMesh.h>

#include "swarmcast/cpp/vdb_bridge.h"

namespace swarmcast {

std::unique_ptr<FloatGrid> mesh_to_level_set(rust::Slice<const double> affine, rust::Slice<const double> points,
                                             rust::Slice<const uint32_t> triangles, float half_width) {
  openvdb::initialize();
  if (points.size() % 3 != 0 || triangles.size() % 3 != 0)
    throw std::invalid_argument("points and triangles must hold 3 entries each");
  const size_t n = points.size() / 3;
  std::vector<openvdb::Vec3s> p(n);
  for (size_t i = 0; i < n; ++i) p[i] = openvdb::Vec3s(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
  std::vector<openvdb::Vec3I> t(triangles.size() / 3);
  for (size_t i = 0; i < t.size(); ++i) {
    for (int k = 0; k < 3; ++k)
      if (triangles[3 * i + k] >= n) throw std::invalid_argument("triangle index out of range");
    t[i] = openvdb::Vec3I(triangles[3 * i], triangles[3 * i + 1], triangles[3 * i + 2]);
  }
  auto xf = detail::transform_from_affine(affine);
  auto grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xf, p, t, half_width);
  return std::unique_ptr<FloatGrid>(new FloatGrid{grid});
}

std::unique_ptr<BoolGrid> sdf_interior_mask(const FloatGrid& level_set, double isovalue) {
  auto mask = openvdb::tools::sdfInteriorMask(*level_set.grid, static_cast<float>(isovalue));
  mask->tree().voxelizeActiveTiles();
  return std::unique_ptr<BoolGrid>(new BoolGrid{mask});
}

std::unique_ptr<FloatGrid> topology_to_level_set(const BoolGrid& mask, int32_t half_width, int32_t closing_steps,
                                                 int32_t dilation, int32_t smoothing_steps) {
  auto grid = openvdb::tools::topologyToLevelSet(*mask.grid, half_width, closing_steps, dilation, smoothing_steps);
  return std::unique_ptr<FloatGrid>(new FloatGrid{grid});
}

std::unique_ptr<FloatGrid> resample_level_set(const FloatGrid& level_set, rust::Slice<const double> affine,
                                              float half_width) {
  auto xf = detail::transform_from_affine(affine);
  auto out = openvdb::FloatGrid::create(static_cast<float>(half_width * xf->voxelSize()[0]));
  out->setTransform(xf);
  out->setGridClass(openvdb::GRID_LEVEL_SET);
  openvdb::tools::resampleToMatch<openvdb::tools::BoxSampler>(*level_set.grid, *out);
  return std::unique_ptr<FloatGrid>(new FloatGrid{out});
}

namespace {
// The mesher's points and polygons into flat arrays (as volumeToMesh copies them).
void copy_mesh(openvdb::tools::VolumeToMesh& mesher, rust::Vec<double>& points, rust::Vec<uint32_t>& triangles,
               rust::Vec<uint32_t>& quads) {
  points.reserve(3 * mesher.pointListSize());
  for (size_t i = 0; i < mesher.pointListSize(); ++i)
    for (int k = 0; k < 3; ++k) points.push_back(mesher.pointList()[i][k]);
  for (size_t n = 0; n < mesher.polygonPoolListSize(); ++n) {
    const openvdb::tools::PolygonPool& pool = mesher.polygonPoolList()[n];
    for (size_t i = 0; i < pool.numQuads(); ++i)
      for (int k = 0; k < 4; ++k) quads.push_back(pool.quad(i)[k]);
    for (size_t i = 0; i < pool.numTriangles(); ++i)
      for (int k = 0; k < 3; ++k) triangles.push_back(pool.triangle(i)[k]);
  }
}
}  // namespace

void volume_to_mesh(const FloatGrid& grid, double isovalue, double adaptivity, rust::Vec<double>& points,
                    rust::Vec<uint32_t>& triangles, rust::Vec<uint32_t>& quads) {
  openvdb::tools::VolumeToMesh mesher(isovalue, adaptivity);
  mesher(*grid.grid);
  copy_mesh(mesher, points, triangles, quads);
}

void volume_to_mesh_weighted(const FloatGrid& grid, const FloatGrid& weights, double isovalue, double adaptivity,
                             rust::Vec<double>& points, rust::Vec<uint32_t>& triangles, rust::Vec<uint32_t>& quads) {
  openvdb::tools::VolumeToMesh mesher(isovalue, adaptivity);
  mesher.setSpatialAdaptivity(weights.grid);
  mesher(*grid.grid);
  copy_mesh(mesher, points, triangles, quads);
}

}  // namespace swarmcast
