//! Voxelization and clustering through the material.

use crate::common::*;
use glam::{DQuat, DVec3, IVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use swarmcast::foundation::bvh::{Containment, TriangleBvh};
use swarmcast::foundation::error::Error;
use swarmcast::foundation::mbb::{minimum_bounding_box, MbbParams};
use swarmcast::foundation::mesh::io::{load_model, Unit};
use swarmcast::foundation::mesh::HygieneParams;
use swarmcast::foundation::shapes::{box_mesh, cylinder};
use swarmcast::stages::cluster::{geodesic_clusters, shortest_path, VoxelGraph};
use swarmcast::stages::voxel::{voxelize, VoxelParams};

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
        let c = IVec3::new(
            rng.random_range(0..v.dims.x as i32),
            rng.random_range(0..v.dims.y as i32),
            rng.random_range(0..v.dims.z as i32),
        );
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
    let solid =
        |min: DVec3, max: DVec3| swarmcast::foundation::solid::Solid::from_mesh(&box_mesh(min, max), "arm").unwrap();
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
    // And it is a shortest one (A* against Dijkstra's distance from its start).
    let cost: u32 = path.windows(2).map(|w| graph.neighbours(w[0]).find(|&(n, _)| n == w[1]).unwrap().1).sum();
    assert_eq!(cost, swarmcast::stages::cluster::distances_from(&graph, tip_a)[base as usize]);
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

/// Cuts the fixture's custom elements (K = 4, 8, 16) with `interface` and
/// checks the exact partition, one piece per module, and that every module
/// vertex not on an interface lies on the designer's surface.
fn partition_is_exact(interface: swarmcast::stages::cut::Interface) {
    use swarmcast::stages::cut::report::measure;
    use swarmcast::stages::cut::{random_line_modules, BaselineParams, CutParams};
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    for (name, k) in [("custom_column_twisted_01", 4), ("custom_node_branching_01", 8), ("custom_shell_01", 16)] {
        let e = model.elements.iter().find(|e| e.name() == name).unwrap();
        let cut = CutParams { interface, ..Default::default() };
        let params = BaselineParams { modules: k, seed: 5, voxel: params(0.04), cut };
        let clustered = random_line_modules(e.mesh(), name, &params).unwrap();
        let volume = e.mesh().signed_volume();
        let (modules, report) = measure(name, e.mesh(), &clustered).unwrap();
        let what = format!("{name} ({interface:?})");
        assert_eq!(modules.len(), k);
        assert_close(report.modules_volume_sum_m3, volume, 1e-6, &format!("{what}: volume sum"));
        assert!(report.max_overlap_m3 < 1e-9 * volume, "{what}: overlap {}", report.max_overlap_m3);
        let h = clustered.voxels.frame.voxel_size;
        for m in &modules {
            // Voxel count and volume agree up to the staircase sliver.
            assert!((m.voxels as f64 * h.powi(3) - m.volume_m3).abs() < 0.35 * m.volume_m3, "{what}: module {}", m.id);
            assert!(!m.neighbours.is_empty());
        }
        // Every module one piece whose surface nowhere touches itself (so its
        // STL is as manifold as its OBJ). Smooth interfaces with Manifold 4:
        // one module of the shell at K = 16 keeps an edge of 0.25 µm that
        // the single-precision weld cannot collapse (its ends' neighbours
        // meet), so its STL merges two vertices; it is counted here and
        // reported by `cluster`, and no more are allowed.
        for m in &modules {
            assert!(m.pieces == 1, "{what}: module {}: {} pieces", m.id, m.pieces);
            if m.self_contacts > 0 {
                eprintln!("{what}: module {}: {} self-contacts", m.id, m.self_contacts);
            }
        }
        let touching: Vec<usize> = modules.iter().filter(|m| m.self_contacts > 0).map(|m| m.id).collect();
        let allowed =
            if interface == swarmcast::stages::cut::Interface::Smooth && name == "custom_shell_01" { 1 } else { 0 };
        assert!(touching.len() <= allowed, "{what}: modules whose surface touches itself: {touching:?}");
        // MeshLab accepts every module, as OBJ and as STL.
        let dir = scratch(&format!("partition_{interface:?}_{name}"));
        let mut files = Vec::new();
        for (i, s) in clustered.modules.solids.iter().enumerate() {
            let mesh = s.to_mesh().unwrap();
            let (obj, stl) = (dir.path(&format!("module_{i}.obj")), dir.path(&format!("module_{i}.stl")));
            swarmcast::foundation::mesh::io::write_obj(
                &obj,
                &[swarmcast::foundation::mesh::io::ObjGroup { name: "module", mesh: &mesh, material: None }],
                None,
            )
            .unwrap();
            swarmcast::foundation::mesh::io::write_stl(&stl, &mesh).unwrap();
            files.push(obj);
            if !touching.contains(&modules[i].id) {
                files.push(stl); // the counted exception's STL is not a closed piece
            }
        }
        for v in crate::meshlab::meshlab(&files) {
            assert!(v.is_closed_piece(), "{what}: {v}");
        }
        // No voxel steps outside: every module vertex lies on the element's
        // surface (within single-precision welding) or on another module (an
        // interface).
        let meshes: Vec<_> = clustered.modules.solids.iter().map(|s| s.to_mesh().unwrap()).collect();
        let surface = SurfaceIndex::new(&[e.mesh()], 0.05);
        let others = SurfaceIndex::new(&meshes.iter().collect::<Vec<_>>(), 0.05);
        let mut on_surface = 0;
        for (i, m) in meshes.iter().enumerate() {
            for p in &m.positions {
                if surface.near(*p, 1e-6, None) {
                    on_surface += 1;
                } else {
                    assert!(
                        others.near(*p, 1e-9, Some(i)),
                        "{what}: module {i} vertex {p} is on neither the surface nor an interface"
                    );
                }
            }
        }
        assert!(on_surface > 0, "{what}: no vertices on the surface");
        eprintln!(
            "{what}: {on_surface} vertices on the surface, {} reassigned, {} welded",
            report.reassigned_fragments, report.welded_vertices
        );
    }
}

#[test]
fn voxel_interfaces_partition_custom_elements_exactly() {
    partition_is_exact(swarmcast::stages::cut::Interface::Voxel);
}

#[test]
fn fine_interfaces_partition_custom_elements_exactly() {
    partition_is_exact(swarmcast::stages::cut::Interface::Fine);
}

#[test]
fn smooth_interfaces_partition_custom_elements_exactly() {
    partition_is_exact(swarmcast::stages::cut::Interface::Smooth);
}

#[test]
fn cluster_command_writes_modules_meshlab_accepts_byte_identically() {
    let dir = scratch("cluster_cli");
    let run = |out: &std::path::Path, threads: &str, interface: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_swarmcast"))
            .env("RAYON_NUM_THREADS", threads)
            .args(["cluster", fixture("sample_model.obj").to_str().unwrap(), "--element", "custom_column_twisted_01"])
            .args([
                "--modules",
                "6",
                "--seed",
                "3",
                "--voxel",
                "0.04",
                "--interface",
                interface,
                "--no-deflection",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    // Smooth interfaces, like the others: byte-identical at 1 and 2 threads.
    let (s1, s2) = (dir.path("s1"), dir.path("s2"));
    let out = run(&s1, "2", "smooth");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(run(&s2, "1", "smooth").status.success());
    for f in ["report.json", "modules.ply", "grids.vdb", "modules/module_0.obj", "modules/module_5.stl"] {
        assert!(
            std::fs::read(s1.join(f)).unwrap() == std::fs::read(s2.join(f)).unwrap(),
            "smooth: {f} differs between 2 threads and 1"
        );
    }
    // Smoothing flattens the interface staircases: less interface area.
    let area = |dir: &std::path::Path| -> f64 {
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
        r["modules"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|m| m["neighbours"].as_array().unwrap().iter().map(|n| n["interface_area_m2"].as_f64().unwrap()))
            .sum::<f64>()
            / 2.0
    };
    // Fine interfaces (the default).
    let (a, b) = (dir.path("a"), dir.path("b"));
    let out = run(&a, "2", "fine");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(run(&b, "1", "fine").status.success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("report.json")).unwrap()).unwrap();
    let modules = report["modules"].as_array().unwrap();
    assert_eq!(modules.len(), 6);
    let (fine_area, smooth_area) = (area(&a), area(&s1));
    assert!(smooth_area < 0.85 * fine_area, "interface area: smooth {smooth_area} m², fine {fine_area} m²");
    for m in modules {
        for key in ["id", "voxels", "volume_m3", "surface_area_m2", "bbox_min", "bbox_max", "neighbours"] {
            assert!(m.get(key).is_some(), "{key}");
        }
    }
    for key in ["name", "volume_m3", "modules_volume_sum_m3", "max_overlap_m3"] {
        assert!(report["element"].get(key).is_some(), "{key}");
    }
    // Every module file, OBJ and STL, fine and smooth, passes MeshLab.
    let mut files = Vec::new();
    for dir in [&a, &s1] {
        for i in 0..6 {
            files.push(dir.join(format!("modules/module_{i}.obj")));
            files.push(dir.join(format!("modules/module_{i}.stl")));
        }
    }
    for v in crate::meshlab::meshlab(&files) {
        assert!(v.is_closed_piece(), "{v}");
        assert!(v.volume.unwrap() > 0.0);
    }
    // Same seed, one thread or two: byte-identical outputs.
    for rel in ["report.json", "modules.ply", "grids.vdb", "modules/module_0.obj", "modules/module_5.stl"] {
        assert_eq!(std::fs::read(a.join(rel)).unwrap(), std::fs::read(b.join(rel)).unwrap(), "{rel} differs");
    }
    let grids = swarmcast::foundation::grid::read_vdb(&a.join("grids.vdb")).unwrap();
    assert_eq!(grids.names(), ["cluster_id", "occupancy"]);
    assert_eq!(grids.cluster("cluster_id").unwrap().active_count(), report["voxels"].as_u64().unwrap() as usize);
    // A wrong element name lists the right ones and writes nothing.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args([
            "cluster",
            fixture("sample_model.obj").to_str().unwrap(),
            "--element",
            "nope",
            "--out",
            dir.path("c").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no element named 'nope' (elements: standard_slab_01,"));
    assert!(!dir.path("c").exists());
}

#[test]
fn cutters_are_closed_manifolds_of_exactly_their_cells() {
    use swarmcast::stages::cut::{cutters, extend_labels, repair_checkerboards, JointShape, RefinedLabels};
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let e = model.elements.iter().find(|e| e.name() == "custom_node_branching_01").unwrap();
    let mbb = minimum_bounding_box(&e.mesh().positions, &MbbParams::default()).unwrap();
    let v = voxelize(e.mesh(), Some(&mbb), &params(0.03)).unwrap();
    let graph = VoxelGraph::new(&v.coords, v.dims);
    let k = 12;
    // Raw labels, no face-connectivity repair: cutters must cope with cells
    // that touch only along edges and at corners.
    let labels = random_clusters(&graph, k, 23);
    let distance = vec![0.0; labels.len()];
    let mut cells = extend_labels(&v, &labels, &distance, 2);
    let changed = repair_checkerboards(&mut cells).unwrap();
    assert!(changed > 0, "this configuration has diagonal contacts to repair");
    let h3 = v.frame.voxel_size.powi(3);
    let mut faces = 0;
    for (i, c) in cutters(&RefinedLabels::uniform(&cells), k, &v.frame, &JointShape::Lattice).meshes.iter().enumerate()
    {
        assert!(c.edge_census().is_closed_manifold(), "cutter {i}");
        let solid = swarmcast::foundation::solid::Solid::from_mesh(c, "cutter")
            .unwrap_or_else(|err| panic!("cutter {i}: {err}"));
        let n = cells.labels.iter().filter(|&&l| l == i as i32).count();
        assert_close(solid.volume(), n as f64 * h3, 1e-9, "cutter volume");
        faces += c.triangles.len();
    }
    // Coplanar faces are merged: far fewer triangles than two per cell face.
    let cell_faces = cells.coords.len() * 6;
    assert!(faces < cell_faces / 2, "{faces} cutter triangles for {} cells", cells.coords.len());
    // Refined: the fine cells next to interfaces, repaired, still give
    // closed cutters of exactly their (mixed-size) cells.
    let fine = RefinedLabels::refined(&cells, 4).unwrap();
    assert!(fine.refined_cells() > 0);
    for (i, c) in cutters(&fine, k, &v.frame, &JointShape::Lattice).meshes.iter().enumerate() {
        assert!(c.edge_census().is_closed_manifold(), "fine cutter {i}");
        let solid = swarmcast::foundation::solid::Solid::from_mesh(c, "cutter")
            .unwrap_or_else(|err| panic!("fine cutter {i}: {err}"));
        assert_close(solid.volume(), fine.cluster_volume(i as i32) * h3, 1e-9, "fine cutter volume");
    }
}
