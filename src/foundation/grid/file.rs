//! Writing several named grids into one `.vdb` file, and reading them back.

use super::{vdb_error, ClusterGrid, FieldGrid, MaskGrid};
use crate::foundation::error::{Error, OutputProblem, Result};
use crate::foundation::ffi::vdb as ffi;
use crate::foundation::output::replace_atomically;
use cxx::UniquePtr;
use std::path::Path;

/// A grid to write, of any value type.
#[derive(Clone, Copy)]
pub enum GridRef<'a> {
    /// Occupancy.
    Mask(&'a MaskGrid),
    /// Cluster ids.
    Cluster(&'a ClusterGrid),
    /// A scalar field.
    Field(&'a FieldGrid),
}

fn path_str(path: &Path) -> Result<&str> {
    path.to_str().ok_or_else(|| Error::Output { path: path.into(), problem: OutputProblem::NotUtf8 })
}

/// Writes the grids, each under its name, into one `.vdb` file, atomically
/// (a temporary file in the same folder, then a rename).
pub fn write_vdb(path: &Path, grids: &[(&str, GridRef<'_>)]) -> Result<()> {
    let mut file = ffi::vdb_file_new().map_err(vdb_error("new vdb file"))?;
    for &(name, grid) in grids {
        let added = match grid {
            GridRef::Mask(g) => ffi::BoolGrid_add_to(g.raw(), file.pin_mut(), name),
            GridRef::Cluster(g) => ffi::Int32Grid_add_to(g.raw(), file.pin_mut(), name),
            GridRef::Field(g) => ffi::FloatGrid_add_to(g.raw(), file.pin_mut(), name),
        };
        added.map_err(vdb_error(name))?;
    }
    replace_atomically(path, |temp| {
        ffi::vdb_file_write(&file, path_str(temp)?).map_err(|e| Error::Vdb {
            context: format!("writing {}", path.display()),
            message: e.what().to_string(),
        })?;
        fix_file_uuid(temp).map_err(|e| Error::io(path, e))
    })
}

/// OpenVDB stamps every file with a random UUID (36 ASCII characters after
/// the 21-byte header start); a fixed one makes equal grids byte-identical
/// files. Readers use it only to tell files apart in caches.
fn fix_file_uuid(path: &Path) -> std::io::Result<()> {
    use std::io::{Read, Seek, SeekFrom, Write};
    const AT: u64 = 8 + 4 + 4 + 4 + 1;
    let mut f = std::fs::OpenOptions::new().read(true).write(true).open(path)?;
    let mut uuid = [0u8; 36];
    f.seek(SeekFrom::Start(AT))?;
    f.read_exact(&mut uuid)?;
    let looks_like_uuid =
        uuid.iter()
            .enumerate()
            .all(|(i, &b)| if [8, 13, 18, 23].contains(&i) { b == b'-' } else { b.is_ascii_hexdigit() });
    if looks_like_uuid {
        f.seek(SeekFrom::Start(AT))?;
        f.write_all(b"5ec0ca57-0000-4000-8000-000000000000")?;
    }
    Ok(())
}

/// The grids of a `.vdb` file.
pub struct VdbContents {
    file: UniquePtr<ffi::VdbFile>,
}

/// Reads every grid of a `.vdb` file.
pub fn read_vdb(path: &Path) -> Result<VdbContents> {
    let file = ffi::vdb_file_read(path_str(path)?)
        .map_err(|e| Error::Vdb { context: format!("reading {}", path.display()), message: e.what().to_string() })?;
    Ok(VdbContents { file })
}

impl VdbContents {
    /// Grid names, sorted (OpenVDB indexes a file's grids by name).
    pub fn names(&self) -> Vec<String> {
        ffi::vdb_file_grid_names(&self.file).unwrap_or_default()
    }
    /// OpenVDB's type name of grid `name` (for example `Tree_int32_5_4_3`).
    pub fn type_name(&self, name: &str) -> Result<String> {
        ffi::vdb_file_grid_type(&self.file, name).map_err(vdb_error(name))
    }
    /// Grid `name` as occupancy.
    pub fn mask(&self, name: &str) -> Result<MaskGrid> {
        Ok(MaskGrid::from_raw(ffi::BoolGrid_from_file(&self.file, name).map_err(vdb_error(name))?))
    }
    /// Grid `name` as cluster ids.
    pub fn cluster(&self, name: &str) -> Result<ClusterGrid> {
        Ok(ClusterGrid::from_raw(ffi::Int32Grid_from_file(&self.file, name).map_err(vdb_error(name))?))
    }
    /// Grid `name` as a scalar field.
    pub fn field(&self, name: &str) -> Result<FieldGrid> {
        Ok(FieldGrid::from_raw(ffi::FloatGrid_from_file(&self.file, name).map_err(vdb_error(name))?))
    }
}

/// OpenVDB's library version, for reports.
pub fn vdb_version() -> String {
    ffi::vdb_library_version().unwrap_or_default()
}
