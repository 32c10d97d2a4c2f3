//! OpenVDB bridge: bulk set/get, leaf iteration, frames, .vdb files.

use crate::common::*;
use glam::{DMat3, DVec3, IVec3};
use std::process::Command;
use swarmcast::foundation::grid::{read_vdb, write_vdb, ClusterGrid, FieldGrid, GridFrame, GridRef, MaskGrid};

fn tilted_frame() -> GridFrame {
    let rotation = DMat3::from_rotation_z(0.4) * DMat3::from_rotation_x(-0.2);
    GridFrame { voxel_size: 0.02, origin: DVec3::new(1.5, -2.0, 0.25), rotation }
}

fn block(n: i32) -> Vec<IVec3> {
    let mut v = Vec::new();
    for i in -n..n {
        for j in 0..n {
            for k in 0..3 {
                v.push(IVec3::new(i, j, k));
            }
        }
    }
    v
}

#[test]
fn bulk_set_get_and_leaf_iteration() {
    let frame = tilted_frame();
    let coords = block(12);
    let mut clusters = ClusterGrid::new_clusters(&frame).unwrap();
    let ids: Vec<i32> = coords.iter().map(|c| (c.x + 100) % 7).collect();
    clusters.set(&coords, &ids).unwrap();
    assert_eq!(clusters.active_count(), coords.len());
    assert_eq!(clusters.background(), -1);
    let (values, active) = clusters.get(&[coords[5], IVec3::new(500, 0, 0)]).unwrap();
    assert_eq!((values[0], active[0]), (ids[5], true));
    assert_eq!((values[1], active[1]), (-1, false));

    let voxels = clusters.active_voxels().unwrap();
    assert_eq!(voxels.coords.len(), coords.len());
    assert_eq!(voxels.leaf_starts.len(), clusters.leaf_count());
    // Every leaf's voxels lie in one 8³ block.
    for (l, &start) in voxels.leaf_starts.iter().enumerate() {
        let end = voxels.leaf_starts.get(l + 1).map_or(voxels.coords.len(), |&e| e as usize);
        let block_of = |c: IVec3| c.div_euclid(IVec3::splat(8));
        assert!(voxels.coords[start as usize..end]
            .iter()
            .all(|&c| block_of(c) == block_of(voxels.coords[start as usize])));
    }
    for (c, v) in voxels.coords.iter().zip(&voxels.values) {
        assert_eq!(*v, (c.x + 100) % 7);
    }
    clusters.deactivate(&coords[..10]).unwrap();
    assert_eq!(clusters.active_count(), coords.len() - 10);
}

#[test]
fn frame_maps_index_to_world_both_ways() {
    let frame = tilted_frame();
    let grid = MaskGrid::new_mask(&frame).unwrap();
    let back = grid.frame().unwrap();
    assert!((back.voxel_size - 0.02).abs() < 1e-15);
    assert!(back.origin.distance(frame.origin) < 1e-12);
    assert!((back.rotation - frame.rotation).abs_diff_eq(DMat3::ZERO, 1e-12));
    let ijk = DVec3::new(3.0, -7.0, 11.0);
    assert!(frame.to_index(frame.to_world(ijk)).distance(ijk) < 1e-9);
    assert!(frame.to_world(DVec3::X).distance(frame.origin + frame.rotation.x_axis * 0.02) < 1e-15);
}

#[test]
fn vdb_file_round_trip_with_named_grids() {
    let dir = scratch("vdb");
    let frame = tilted_frame();
    let coords = block(10);
    let mut occupancy = MaskGrid::new_mask(&frame).unwrap();
    occupancy.activate(&coords).unwrap();
    let mut clusters = ClusterGrid::new_clusters(&frame).unwrap();
    clusters.set(&coords, &coords.iter().map(|c| c.x.rem_euclid(4)).collect::<Vec<_>>()).unwrap();
    let mut deflection = FieldGrid::new(0.0, &frame).unwrap();
    let field: Vec<f32> = coords.iter().map(|c| c.y as f32 * 0.001 - 0.5).collect();
    deflection.set(&coords, &field).unwrap();

    let path = dir.path("element.vdb");
    write_vdb(
        &path,
        &[
            ("occupancy", GridRef::Mask(&occupancy)),
            ("cluster_id", GridRef::Cluster(&clusters)),
            ("deflection", GridRef::Field(&deflection)),
        ],
    )
    .unwrap();

    let contents = read_vdb(&path).unwrap();
    assert_eq!(contents.names(), ["cluster_id", "deflection", "occupancy"], "sorted by name");
    assert!(contents.type_name("cluster_id").unwrap().contains("int32"));
    let occ = contents.mask("occupancy").unwrap();
    assert_eq!(occ.active_count(), coords.len());
    let cl = contents.cluster("cluster_id").unwrap();
    let (ids, _) = cl.get(&coords).unwrap();
    assert!(ids.iter().zip(&coords).all(|(&id, c)| id == c.x.rem_euclid(4)));
    assert_eq!(cl.background(), -1);
    let df = contents.field("deflection").unwrap();
    assert_eq!(df.get(&coords).unwrap().0, field);
    let f = df.frame().unwrap();
    assert!((f.voxel_size - frame.voxel_size).abs() < 1e-15 && f.origin.distance(frame.origin) < 1e-12);
    assert!((f.rotation - frame.rotation).abs_diff_eq(DMat3::ZERO, 1e-12));
    assert!(contents.cluster("deflection").is_err(), "a float grid is not an int32 grid");
    assert!(contents.field("missing").err().unwrap().to_string().contains("no grid named 'missing'"));

    // OpenVDB's own tool reads the file too.
    let out = Command::new("vdb_print")
        .arg("-l")
        .arg(&path)
        .output()
        .expect("vdb_print not found: run scripts/setup (installs libopenvdb-tools)");
    assert!(out.status.success(), "vdb_print failed: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    for name in ["occupancy", "cluster_id", "deflection"] {
        assert!(text.contains(name), "vdb_print does not list {name}:\n{text}");
    }
    assert!(text.contains(&format!("{} voxels", coords.len())) || text.contains(&coords.len().to_string()), "{text}");
}

#[test]
fn reading_a_bad_vdb_is_an_error() {
    let dir = scratch("bad_vdb");
    let path = dir.path("bad.vdb");
    std::fs::write(&path, b"not a vdb").unwrap();
    let err = read_vdb(&path).err().expect("garbage must not read").to_string();
    assert!(err.contains("bad.vdb"), "{err}");
}

#[test]
fn openvdb_interior_mask_agrees_with_our_voxelization() {
    use swarmcast::foundation::grid::mesh_to_level_set;
    use swarmcast::foundation::mbb::{minimum_bounding_box, MbbParams};
    use swarmcast::stages::voxel::{voxelize, VoxelParams};
    let model = swarmcast::foundation::mesh::io::load_model(
        &fixture("sample_model.obj"),
        swarmcast::foundation::mesh::io::Unit::M,
        &Default::default(),
    )
    .unwrap();
    let e = model.elements.iter().find(|e| e.name() == "custom_column_twisted_01").unwrap();
    let mbb = minimum_bounding_box(&e.mesh().positions, &MbbParams::default()).unwrap();
    let ours = voxelize(e.mesh(), Some(&mbb), &VoxelParams { voxel_size: 0.02, ..Default::default() }).unwrap();
    let level_set = mesh_to_level_set(e.mesh(), &ours.frame, 3.0).unwrap();
    let theirs = level_set.interior_mask(0.0).unwrap().active_voxels().unwrap().coords;
    let mine: std::collections::HashSet<IVec3> = ours.coords.iter().copied().collect();
    let common = theirs.iter().filter(|c| mine.contains(c)).count();
    // The same voxels up to single-precision distances at the surface.
    let differ = ours.coords.len() + theirs.len() - 2 * common;
    assert!(differ * 200 < ours.coords.len(), "{differ} of {} voxels differ", ours.coords.len());
}

#[test]
fn smoothed_level_set_of_voxels_meshes_closed_and_outward() {
    use swarmcast::foundation::grid::TopologyLevelSet;
    let frame =
        GridFrame { voxel_size: 0.1, origin: DVec3::new(3.0, -2.0, 1.0), rotation: DMat3::from_rotation_z(0.3) };
    let cells: Vec<IVec3> =
        (0..10).flat_map(|x| (0..6).flat_map(move |y| (0..4).map(move |z| IVec3::new(x, y, z)))).collect();
    let mut mask = MaskGrid::new_mask(&frame).unwrap();
    mask.activate(&cells).unwrap();
    let params = TopologyLevelSet { half_width: 3, closing_steps: 1, dilation: 0, smoothing_steps: 2 };
    let level_set = mask.to_level_set(&params).unwrap();
    let fine = GridFrame { voxel_size: 0.025, ..frame };
    for ls in [level_set.try_clone().unwrap(), level_set.resampled(&fine, 3.0).unwrap()] {
        let mesh = ls.to_mesh(0.0, 0.0).unwrap();
        assert!(mesh.edge_census().is_closed_manifold());
        let volume = mesh.signed_volume();
        // A 1 × 0.6 × 0.4 m block of voxels, corners rounded by smoothing.
        assert!(volume > 0.8 * 0.24 && volume < 1.02 * 0.24, "volume {volume}");
    }
}
