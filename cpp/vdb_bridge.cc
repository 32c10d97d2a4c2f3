#include "swarmcast/cpp/vdb_bridge.h"

#include <fstream>
#include <stdexcept>
#include <string>

#include <openvdb/io/File.h>

#include "swarmcast/src/foundation/ffi/vdb.rs.h"

namespace swarmcast {

namespace {

void ensure_initialized() { openvdb::initialize(); }

}  // namespace

openvdb::math::Transform::Ptr detail::transform_from_affine(rust::Slice<const double> a) {
  if (a.size() != 12) throw std::invalid_argument("affine must have 12 entries");
  // OpenVDB multiplies row vectors: world = ijk * M, translation in the last row.
  openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) m(col, row) = a[row * 4 + col];
    m(3, row) = a[row * 4 + 3];
  }
  return openvdb::math::Transform::createLinearTransform(m);
}

namespace {

void affine_from_transform(const openvdb::math::Transform& xf, rust::Slice<double> a) {
  if (a.size() != 12) throw std::invalid_argument("affine must have 12 entries");
  const openvdb::Vec3d t = xf.indexToWorld(openvdb::Vec3d(0, 0, 0));
  for (int col = 0; col < 3; ++col) {
    openvdb::Vec3d e(0, 0, 0);
    e[col] = 1;
    const openvdb::Vec3d c = xf.indexToWorld(e) - t;
    for (int row = 0; row < 3; ++row) a[row * 4 + col] = c[row];
  }
  for (int row = 0; row < 3; ++row) a[row * 4 + 3] = t[row];
}

openvdb::Coord coord_at(rust::Slice<const int32_t> ijk, size_t i) {
  return openvdb::Coord(ijk[3 * i], ijk[3 * i + 1], ijk[3 * i + 2]);
}

void check_lengths(rust::Slice<const int32_t> ijk, size_t n) {
  if (ijk.size() != 3 * n) throw std::invalid_argument("ijk must hold 3 coordinates per value");
}

openvdb::GridBase::Ptr find_grid(const VdbFile& file, rust::Str name) {
  const std::string wanted(name);
  for (const auto& g : file.grids)
    if (g->getName() == wanted) return g;
  throw std::runtime_error("no grid named '" + wanted + "'");
}

// Rust's bool crosses as uint8_t; the other value types are the same on both sides.
template <typename V> V to_rust(V v) { return v; }
inline uint8_t to_rust(bool v) { return v ? 1 : 0; }

}  // namespace

#define SWARMCAST_VDB_GRID_IMPL(Name, VdbGrid, RustValue)                                       \
  std::unique_ptr<Name> Name##_new(RustValue background, rust::Slice<const double> affine) {    \
    ensure_initialized();                                                                      \
    auto grid = VdbGrid::create(static_cast<VdbGrid::ValueType>(background));                  \
    grid->setTransform(detail::transform_from_affine(affine));                                         \
    return std::unique_ptr<Name>(new Name{grid});                                               \
  }                                                                                            \
  std::unique_ptr<Name> Name##_clone(const Name& g) {                                          \
    return std::unique_ptr<Name>(new Name{g.grid->deepCopy()});                                 \
  }                                                                                            \
  void Name##_set(Name& g, rust::Slice<const int32_t> ijk, rust::Slice<const RustValue> values) { \
    check_lengths(ijk, values.size());                                                         \
    auto acc = g.grid->getAccessor();                                                          \
    for (size_t i = 0; i < values.size(); ++i)                                                 \
      acc.setValueOn(coord_at(ijk, i), static_cast<VdbGrid::ValueType>(values[i]));            \
  }                                                                                            \
  void Name##_deactivate(Name& g, rust::Slice<const int32_t> ijk) {                            \
    if (ijk.size() % 3 != 0) throw std::invalid_argument("ijk length must divide by 3");       \
    auto acc = g.grid->getAccessor();                                                          \
    const auto bg = g.grid->background();                                                      \
    for (size_t i = 0; i < ijk.size() / 3; ++i) acc.setValueOff(coord_at(ijk, i), bg);         \
  }                                                                                            \
  void Name##_get(const Name& g, rust::Slice<const int32_t> ijk, rust::Slice<RustValue> values, \
                  rust::Slice<uint8_t> active) {                                               \
    check_lengths(ijk, values.size());                                                         \
    if (active.size() != values.size())                                                        \
      throw std::invalid_argument("active must have one entry per value");                     \
    auto acc = g.grid->getConstAccessor();                                                     \
    for (size_t i = 0; i < values.size(); ++i) {                                               \
      VdbGrid::ValueType v;                                                                    \
      active[i] = acc.probeValue(coord_at(ijk, i), v) ? 1 : 0;                                 \
      values[i] = to_rust(v);                                                                  \
    }                                                                                          \
  }                                                                                            \
  size_t Name##_active_count(const Name& g) { return g.grid->activeVoxelCount(); }             \
  size_t Name##_leaf_count(const Name& g) { return g.grid->tree().leafCount(); }               \
  void Name##_active(const Name& g, rust::Vec<int32_t>& ijk, rust::Vec<RustValue>& values,     \
                     rust::Vec<uint32_t>& leaf_starts) {                                       \
    if (g.grid->tree().activeTileCount() > 0)                                                  \
      throw std::runtime_error("grid has active tiles; voxelize them before iterating");       \
    const size_t n = g.grid->activeVoxelCount();                                               \
    ijk.reserve(3 * n);                                                                        \
    values.reserve(n);                                                                         \
    for (auto leaf = g.grid->tree().cbeginLeaf(); leaf; ++leaf) {                              \
      leaf_starts.push_back(static_cast<uint32_t>(values.size()));                             \
      for (auto v = leaf->cbeginValueOn(); v; ++v) {                                           \
        const openvdb::Coord c = v.getCoord();                                                 \
        ijk.push_back(c.x());                                                                  \
        ijk.push_back(c.y());                                                                  \
        ijk.push_back(c.z());                                                                  \
        values.push_back(to_rust(*v));                                                         \
      }                                                                                        \
    }                                                                                          \
  }                                                                                            \
  RustValue Name##_background(const Name& g) { return to_rust(g.grid->background()); }         \
  void Name##_affine(const Name& g, rust::Slice<double> affine) {                              \
    affine_from_transform(g.grid->transform(), affine);                                        \
  }                                                                                            \
  void Name##_add_to(const Name& g, VdbFile& file, rust::Str name) {                           \
    auto copy = g.grid->copyGrid(); /* shares the tree; only the name differs */              \
    copy->setName(std::string(name));                                                          \
    file.grids.push_back(copy);                                                                \
  }                                                                                            \
  std::unique_ptr<Name> Name##_from_file(const VdbFile& file, rust::Str name) {                \
    auto grid = openvdb::GridBase::grid<VdbGrid>(find_grid(file, name));                       \
    if (!grid) throw std::runtime_error("grid '" + std::string(name) + "' is not of type " #VdbGrid); \
    auto copy = grid->deepCopy();                                                              \
    copy->tree().voxelizeActiveTiles();                                                        \
    return std::unique_ptr<Name>(new Name{copy});                                               \
  }

SWARMCAST_VDB_GRID_IMPL(BoolGrid, openvdb::BoolGrid, uint8_t)
SWARMCAST_VDB_GRID_IMPL(Int32Grid, openvdb::Int32Grid, int32_t)
SWARMCAST_VDB_GRID_IMPL(FloatGrid, openvdb::FloatGrid, float)

std::unique_ptr<VdbFile> vdb_file_new() { return std::unique_ptr<VdbFile>(new VdbFile{}); }

namespace {

// io::File::write does not look at its stream after writing: a full disk, or
// an exception (std::bad_alloc) that the stream swallowed into its badbit,
// leaves a short file and no error. This writes the same archive (what
// io::File::write writes: seekable, default compression) to a stream that
// throws instead.
class ArchiveWriter : public openvdb::io::Archive {
 public:
  void write_to(std::ostream& os, const openvdb::GridPtrVec& grids) const {
    Archive::write(os, grids, /*seekable=*/true);
  }
};

}  // namespace

void vdb_file_write(const VdbFile& file, rust::Str path) {
  ensure_initialized();
  std::ofstream out(std::string(path), std::ios_base::out | std::ios_base::binary | std::ios_base::trunc);
  if (!out) throw std::runtime_error("could not open the file for writing");
  out.exceptions(std::ios_base::failbit | std::ios_base::badbit);
  try {
    ArchiveWriter().write_to(out, file.grids);
    out.close();
  } catch (const std::ios_base::failure& e) {
    // A full disk says only "basic_ios::clear: iostream error".
    throw std::runtime_error(std::string("could not write the file (") + e.what() + ")");
  }
}

std::unique_ptr<VdbFile> vdb_file_read(rust::Str path) {
  ensure_initialized();
  openvdb::io::File in{std::string(path)};
  in.open();
  auto result = std::unique_ptr<VdbFile>(new VdbFile{});
  result->grids = *in.getGrids();
  in.close();
  return result;
}

rust::Vec<rust::String> vdb_file_grid_names(const VdbFile& file) {
  rust::Vec<rust::String> names;
  for (const auto& g : file.grids) names.push_back(rust::String(g->getName()));
  return names;
}

rust::String vdb_file_grid_type(const VdbFile& file, rust::Str name) {
  return rust::String(find_grid(file, name)->type());
}

rust::String vdb_library_version() { return rust::String(openvdb::getLibraryVersionString()); }

}  // namespace swarmcast
