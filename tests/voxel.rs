//! Voxelization and clustering through the material.

use crate::common::*;
use glam::{DQuat, DVec3, IVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use swarmcast::bvh::{Containment, TriangleBvh};
use swarmcast::classify::{minimum_bounding_box, MbbParams};
use swarmcast::cluster::{geodesic_clusters, shortest_path, VoxelGraph};
use swarmcast::error::Error;
use swarmcast::mesh::io::{load_model, Unit};
use swarmcast::mesh::HygieneParams;
use swarmcast::shapes::{box_mesh, cylinder};
use swarmcast::voxel::{voxelize, VoxelParams};

fn params(h: f64) -> VoxelParams {
    VoxelParams { voxel_size: h, ..Default::default() }
}

#[test]
fn a_box_voxelizes_exactly_in_its_own_frame_however_it_is_turned() {
    let plain = box_mesh(DVec3::ZERO, DVec3::new(1.0, 0.6, 0.4));
    let v = voxelize(&plain, None, &params(0.1)).unwrap();
    assert_eq!(v.coords.len(), 10 * 6 * 4);
    let q = DQuat::from_euler(glam::EulerRot::XYZ, 0.4, -0.9, 1.3);
    let turned = plain.map_positions(|p| q * p + DVec3::new(50.0, -20.0, 3.0));
    let mbb = minimum_bounding_box(&turned.positions, &MbbParams::default()).unwrap();
    let v = voxelize(&turned, Some(&mbb), &params(0.1)).unwrap();
    assert_eq!(v.coords.len(), 240, "planar faces stay planar in the element's frame");
    // Every voxel centre is inside the turned box.
    let bvh = TriangleBvh::new(&turned);
    for c in &v.coords {
        assert_eq!(bvh.contains(v.frame.to_world(c.as_dvec3())), Containment::Inside);
    }
}

#[test]
fn occupancy_is_exactly_centre_containment() {
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let e = model.elements.iter().find(|e| e.name() == "custom_column_twisted_01").unwrap();
    let mbb = minimum_bounding_box(&e.mesh().positions, &MbbParams::default()).unwrap();
    let v = voxelize(e.mesh(), Some(&mbb), &params(0.03)).unwrap();
    let occupied: std::collections::HashSet<IVec3> = v.coords.iter().copied().collect();
    let bvh = TriangleBvh::new(e.mesh());
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..4000 {
        let c = IVec3::new(rng.random_range(0..v.dims.x as i32), rng.random_range(0..v.dims.y as i32), rng.random_range(0..v.dims.z as i32));
        let inside = bvh.contains(v.frame.to_world(c.as_dvec3())) == Containment::Inside;
        assert_eq!(occupied.contains(&c), inside, "voxel {c}");
    }
    assert_close(v.volume(), e.mesh().signed_volume(), 0.03, "voxel volume");
}

#[test]
fn cylinder_volume_converges() {
    let c = cylinder(DVec3::ZERO, 0.5, 1.0, 128);
    let exact = c.signed_volume();
    let v = voxelize(&c, None, &params(0.02)).unwrap();
    assert_close(v.volume(), exact, 0.01, "voxel volume at 0.02 m");
    let grid = v.to_mask_grid().unwrap();
    assert_eq!(grid.active_count(), v.coords.len());
}

#[test]
fn voxel_limit_says_which_size_fits() {
    let b = box_mesh(DVec3::ZERO, DVec3::splat(2.0));
    let err = voxelize(&b, None, &VoxelParams { voxel_size: 0.01, max_voxels: 100_000 }).unwrap_err();
    assert_eq!(
        err.to_string(),
        "voxel size 0.01 m needs about 8000000 voxels, over the limit of 100000; a voxel size of 0.0435 m or larger fits"
    );
    let Error::VoxelLimit { suggested_m, .. } = err else { panic!("{err}") };
    let v = voxelize(&b, None, &VoxelParams { voxel_size: suggested_m, max_voxels: 100_000 }).unwrap();
    assert!(v.coords.len() <= 100_000);
}

/// Voxels of one label, 26-connected?
fn connected(graph: &VoxelGraph, labels: &[i32], label: i32) -> bool {
    let members: Vec<u32> = (0..graph.len() as u32).filter(|&v| labels[v as usize] == label).collect();
    let Some(&start) = members.first() else { return true };
    let mut seen = vec![false; graph.len()];
    let mut queue = VecDeque::from([start]);
    seen[start as usize] = true;
    let mut count = 0;
    while let Some(v) = queue.pop_front() {
        count += 1;
        for (u, _) in graph.neighbours(v) {
            if !seen[u as usize] && labels[u as usize] == label {
                seen[u as usize] = true;
                queue.push_back(u);
            }
        }
    }
    count == members.len()
}

#[test]
fn clusters_are_connected_nearest_through_material_and_deterministic() {
    // A U-shaped element: straight-line nearness and through-material nearness differ.
    let solid = |min: DVec3, max: DVec3| swarmcast::solid::Solid::from_mesh(&box_mesh(min, max), "arm").unwrap();
    let u = solid(DVec3::ZERO, DVec3::new(0.3, 2.0, 0.3))
        .union(&solid(DVec3::new(1.7, 0.0, 0.0), DVec3::new(2.0, 2.0, 0.3)), "U")
        .unwrap()
        .union(&solid(DVec3::ZERO, DVec3::new(2.0, 0.3, 0.3)), "U")
        .unwrap()
        .to_mesh()
        .unwrap();
    let v = voxelize(&u, None, &params(0.05)).unwrap();
    let graph = VoxelGraph::new(&v.coords, v.dims);
    let at = |p: DVec3| graph.id(v.frame.to_index(p).round().as_ivec3()).expect("inside");
    // Two sources at the tips of the U's arms, a third in the base.
    let tip_a = at(DVec3::new(0.15, 1.9, 0.15));
    let tip_b = at(DVec3::new(1.85, 1.9, 0.15));
    let base = at(DVec3::new(1.0, 0.15, 0.15));
    let path = shortest_path(&graph, tip_a, base).unwrap();
    assert_eq!((path[0], *path.last().unwrap()), (tip_a, base));
    // The path stays in material and goes round the bend.
    for w in path.windows(2) {
        assert!(graph.neighbours(w[0]).any(|(n, _)| n == w[1]));
    }
    let sources = vec![path.clone(), vec![tip_b]];
    let c = geodesic_clusters(&graph, &sources).unwrap();
    assert!(c.labels.iter().all(|&l| l == 0 || l == 1));
    assert!(connected(&graph, &c.labels, 0) && connected(&graph, &c.labels, 1));
    // Every voxel's distance is consistent with its neighbours (a true shortest-path labelling).
    for vtx in 0..graph.len() as u32 {
        let d = c.distance[vtx as usize];
        if d == 0 {
            continue;
        }
        let best = graph.neighbours(vtx).map(|(n, w)| c.distance[n as usize].saturating_add(w)).min().unwrap();
        assert_eq!(d, best, "voxel {vtx}");
    }
    // The top of arm b is nearer to tip_b through the material even where it is
    // nearer in a straight line to arm a's path across the gap.
    let arm_b = at(DVec3::new(1.85, 1.2, 0.15));
    assert_eq!(c.labels[arm_b as usize], 1);
    assert_eq!(geodesic_clusters(&graph, &sources).unwrap(), c, "deterministic");
    // Errors are named.
    assert!(geodesic_clusters(&graph, &[vec![]]).unwrap_err().to_string().contains("source set 0 is empty"));
    assert!(geodesic_clusters(&graph, &[vec![u32::MAX - 1]]).is_err());
}

#[test]
fn no_path_between_separate_pieces() {
    let mut two = box_mesh(DVec3::ZERO, DVec3::splat(0.3));
    two.append(&box_mesh(DVec3::splat(1.0), DVec3::splat(1.3)));
    let v = voxelize(&two, None, &params(0.1)).unwrap();
    let graph = VoxelGraph::new(&v.coords, v.dims);
    assert_eq!(graph.len(), 54);
    assert!(shortest_path(&graph, 0, graph.len() as u32 - 1).is_none());
    let c = geodesic_clusters(&graph, &[vec![0]]).unwrap();
    assert_eq!(c.labels.iter().filter(|&&l| l == -1).count(), 27);
}

fn random_clusters(graph: &VoxelGraph, k: usize, seed: u64) -> Vec<i32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sources: Vec<Vec<u32>> = (0..k)
        .map(|_| {
            let (a, b) = (rng.random_range(0..graph.len() as u32), rng.random_range(0..graph.len() as u32));
            shortest_path(graph, a, b).unwrap()
        })
        .collect();
    geodesic_clusters(graph, &sources).unwrap().labels
}

#[test]
fn cutters_are_manifold_and_modules_partition_the_element_exactly() {
    use swarmcast::cut::{cluster_cutters, extend_labels, extract_modules};
    use swarmcast::solid::Solid;
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    for (name, k) in [("custom_column_twisted_01", 4), ("custom_node_branching_01", 6), ("custom_shell_01", 16)] {
        let e = model.elements.iter().find(|e| e.name() == name).unwrap();
        let mbb = minimum_bounding_box(&e.mesh().positions, &MbbParams::default()).unwrap();
        let v = voxelize(e.mesh(), Some(&mbb), &params(0.04)).unwrap();
        let graph = VoxelGraph::new(&v.coords, v.dims);
        let labels = random_clusters(&graph, k, 17);
        let mut cells = extend_labels(&v, &labels, 2);
        swarmcast::cut::repair_checkerboards(&mut cells).unwrap();
        let cutters = cluster_cutters(&cells, k, &v.frame);
        let h3 = v.frame.voxel_size.powi(3);
        for (i, c) in cutters.iter().enumerate() {
            let census = c.edge_census();
            assert!(census.is_closed_manifold(), "{name} cutter {i}: {census:?}");
            let solid = Solid::from_mesh(c, "cutter").unwrap_or_else(|err| panic!("{name} cutter {i}: {err}"));
            let cells_in = cells.labels.iter().filter(|&&l| l == i as i32).count();
            assert_close(solid.volume(), cells_in as f64 * h3, 1e-9, "cutter volume");
        }
        let extracted = extract_modules(e.mesh(), &cutters, name).unwrap();
        let solids = extracted.solids;
        let modules: Vec<_> = solids.iter().map(|s| s.to_mesh().unwrap()).collect();
        let total: f64 = modules.iter().map(|m| m.signed_volume()).sum();
        assert_close(total, e.mesh().signed_volume(), 1e-6, &format!("{name}: module volumes"));
        for i in 0..k {
            assert!(modules[i].edge_census().is_closed_manifold());
            // Not yet guaranteed: a sliver of ~1e-8 m³ can stay a second piece
            // of its module (issue 4 stays open for it); bounded here.
            assert!(solids[i].component_count().unwrap() <= 2, "{name}: module {i}");
            for j in i + 1..k {
                let overlap = solids[i].boolean(&solids[j], swarmcast::solid::BooleanOp::Intersection).unwrap().map_or(0.0, |s| s.volume());
                assert!(overlap < 1e-9 * e.mesh().signed_volume(), "{name}: modules {i} and {j} overlap by {overlap}");
            }
        }
    }
}
