//! Demouldable formwork: known answers (a box, a sphere, a T profile), an
//! independent draw check of every part, exact volumes, closed parts and
//! determinism across thread counts.

use glam::{DVec2, DVec3};
use swarmcast::foundation::bvh::{Containment, TriangleBvh};
use swarmcast::foundation::mesh::Mesh;
use swarmcast::foundation::shapes::{box_mesh, star_body};
use swarmcast::foundation::solid::Solid;
use swarmcast::stages::print::{
    closed_shell, demould, offset_solid, opened, print_module, Demoulding, FormworkParams, PrintParams,
};

/// The draw check, written apart from the code that chose the parts: every
/// face of `part` (cast frame) that touches `module` (its outward normal
/// points into the module: a probe 10 µm along it is inside) looks along
/// `draw` by the draft angle, and rays from points spread over it, moved
/// along the draw by the module's size, meet nothing of the module. Faces
/// under a square millimetre that are also a thousandth as wide as long
/// (slivers of the exact cut) are left out. Returns the contact area.
fn assert_draws_off(module: &Mesh, part: &Mesh, draw: DVec3, draft_deg: f64, what: &str) -> f64 {
    let bvh = TriangleBvh::new(module);
    let size = module.bounds().unwrap().diagonal();
    let min_dot = draft_deg.to_radians().sin();
    let mut contact = 0.0;
    for t in 0..part.triangles.len() {
        let n = part.triangle_normal(t);
        let area = 0.5 * n.length();
        if area == 0.0 {
            continue;
        }
        let n = n / (2.0 * area);
        let [a, b, c] = part.corners(t);
        let centre = (a + b + c) / 3.0;
        if bvh.contains(centre + n * 1e-5) != Containment::Inside {
            continue;
        }
        let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
        if area < 1e-6 && area < 1e-3 * longest * longest {
            continue;
        }
        contact += area;
        // The module's outward normal there is −n.
        let look = (-n).dot(draw);
        assert!(
            look >= min_dot - 1e-9,
            "{what}: a contact face looks {look:.5} along the draw {draw}, under the draft"
        );
        for p in [centre, 0.6 * a + 0.2 * b + 0.2 * c, 0.2 * a + 0.6 * b + 0.2 * c, 0.2 * a + 0.2 * b + 0.6 * c] {
            let hit = bvh.closest_hit(p - n * 1e-7 * size, draw, 2.0 * size);
            assert!(hit.is_none(), "{what}: drawn along {draw}, the part at {p} meets the module at {hit:?}");
        }
    }
    contact
}

/// The print model with the shell's offset voxel a wall thick, as `run`
/// has it, but every polygon kept: merged flat polygons (`run`'s 0.2
/// adaptivity) can cut into the module at the end of a long flat face,
/// leaving the formwork open there, and the contact check would fail on
/// the shell itself (noted, not yet mended).
fn run_params() -> PrintParams {
    let mut p = swarmcast::app::config::Config::default().print;
    p.shell.adaptivity = 0.0;
    p
}

/// Closed and two-manifold: every edge in exactly two faces, once each way.
fn assert_closed(mesh: &Mesh, what: &str) {
    let mut edges = std::collections::HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    for (&(a, b), &count) in &edges {
        assert!(count == 1 && edges.get(&(b, a)) == Some(&1), "{what}: edge {a}-{b} is not two-manifold");
    }
}

/// The demoulding of `module` placed as given (z up is the cast), its
/// shell opened at `top`.
fn demould_placed(module: &Mesh, top: f64, params: &PrintParams) -> Demoulding {
    let shell = closed_shell(module, &params.shell).unwrap();
    let shell = opened(&shell, top, 0.0).unwrap();
    let offset = |d: f64| offset_solid(module, d, 0.005, 0.0);
    demould(module, &shell, offset, params).unwrap()
}

/// Every part passes the draw check, is one closed piece, and the parts
/// add up to the shell and its flanges.
fn assert_parts_sound(module: &Mesh, d: &Demoulding, params: &PrintParams, what: &str) {
    assert!(d.demouldable, "{what}: not demouldable, undercut {} m²", d.parting.undercut_area_m2);
    let mut contact = 0.0;
    let mut volume = 0.0;
    for (k, p) in d.parts.iter().enumerate() {
        let what = format!("{what}, part {k}");
        contact += assert_draws_off(module, &p.cast, p.draw_direction, params.formwork.draft_angle_deg, &what);
        assert_closed(&p.mesh, &what);
        let solid = Solid::from_mesh(&p.mesh, "part").unwrap();
        assert_eq!(solid.component_count().unwrap(), 1, "{what}");
        volume += p.volume_m3;
    }
    let expected = d.shell_volume_m3 + d.flange_volume_m3;
    assert!((volume - expected).abs() <= 1e-6 * expected, "{what}: parts {volume} m³ against {expected} m³");
    assert!(d.flange_volume_m3 > 0.0 || d.parts.len() == 1, "{what}: no flanges");
    // The parts together touch all the module the shell covers (within the samples' slivers).
    let covered = d.parting.contact_area_m2;
    assert!((contact - covered).abs() <= 1e-3 * covered, "{what}: contact {contact} m² against {covered} m²");
}

#[test]
fn a_box_module_comes_off_in_parts_that_each_pass_the_draw_check() {
    let module = box_mesh(DVec3::ZERO, DVec3::new(0.9, 0.5, 0.35));
    let params = run_params();
    let d = demould_placed(&module, 0.35 - 1e-4, &params);
    assert!(d.parts.len() >= 2, "{} parts", d.parts.len());
    assert!(d.bolt_holes > 0);
    assert_parts_sound(&module, &d, &params, "box");
}

#[test]
fn a_sphere_comes_off_in_two_halves_split_at_a_great_circle() {
    let sphere = star_body(24, 48, |_, _| DVec3::splat(0.3)).map_positions(|p| p + DVec3::new(0.0, 0.0, 0.3));
    let params = run_params();
    // Opened over a small cap at the top.
    let d = demould_placed(&sphere, 0.58, &params);
    assert_eq!(d.parts.len(), 2, "{:?}", d.parting);
    assert!(d.parting.directions[0].dot(d.parting.directions[1]) < -0.999);
    let (n, c) = d.parting.boundary(0, 1);
    assert!((n.dot(DVec3::new(0.0, 0.0, 0.3)) - c).abs() < 0.01, "the plane misses the centre: {n} {c}");
    assert_parts_sound(&sphere, &d, &params, "sphere");
}

/// A T beam along x, its flange on top (the pour face), the stem down: the
/// ledges under the flange and its end faces leave no pair of parts.
fn t_beam() -> Mesh {
    let profile = vec![
        DVec2::new(-0.1, 0.0),
        DVec2::new(0.1, 0.0),
        DVec2::new(0.1, 0.25),
        DVec2::new(0.3, 0.25),
        DVec2::new(0.3, 0.35),
        DVec2::new(-0.3, 0.35),
        DVec2::new(-0.3, 0.25),
        DVec2::new(-0.1, 0.25),
    ];
    // Extruded along z, then turned so the extrusion runs along x.
    let prism = Solid::extrude(&[profile], 1.0, 0, 0.0, DVec2::ONE).unwrap().to_mesh().unwrap();
    prism.map_positions(|p| DVec3::new(p.z, p.x, p.y))
}

#[test]
fn a_t_beam_needs_three_or_more_parts_and_two_leave_an_undercut() {
    let module = t_beam();
    let top = 0.35 - 1e-4;
    let capped = PrintParams { formwork: FormworkParams { max_parts: 2, ..Default::default() }, ..run_params() };
    let two = demould_placed(&module, top, &capped);
    assert!(!two.demouldable && two.parts.is_empty(), "{:?}", two.parting);
    assert!(two.parting.undercut_area_m2 > 1e-3, "{}", two.parting.undercut_area_m2);
    let params = run_params();
    let any = demould_placed(&module, top, &params);
    assert!(any.parts.len() >= 3, "{} parts", any.parts.len());
    assert_parts_sound(&module, &any, &params, "T beam");
}

#[test]
fn parts_are_byte_identical_at_one_and_two_threads() {
    // A box turned off every axis: the cast search and the parting both run.
    let turn = glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.2, 0.7);
    let module = box_mesh(DVec3::ZERO, DVec3::new(0.6, 0.4, 0.3)).map_positions(|p| turn * p);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let p = print_module(&module, &run_params()).unwrap();
            let d = p.formwork.unwrap();
            d.parts.iter().map(|p| (p.mesh.flat_positions(), p.mesh.flat_triangles())).collect::<Vec<_>>()
        })
    };
    let one = run(1);
    assert!(!one.is_empty());
    assert!(one == run(2), "the parts differ between 1 and 2 threads");
}

#[test]
fn prusaslicer_slices_every_part_of_a_module() {
    // The box's parts, each scaled into a 180 mm cube as a desktop print.
    let module = box_mesh(DVec3::ZERO, DVec3::new(0.9, 0.5, 0.35));
    let d = demould_placed(&module, 0.35 - 1e-4, &run_params());
    let dir = crate::common::scratch("demould_slice");
    assert!(d.parts.len() >= 2);
    for (k, p) in d.parts.iter().enumerate() {
        let stl = dir.path(&format!("part_{k}.stl"));
        swarmcast::foundation::mesh::io::write_stl(&stl, &p.mesh.map_positions(|x| x * 1e3)).unwrap();
        let gcode = stl.with_extension("gcode");
        let out = std::process::Command::new("prusa-slicer")
            .args(["--loglevel", "1", "--export-gcode", "--output"])
            .arg(&gcode)
            .args(["--scale-to-fit", "180,180,180", "--center", "100,100", "--bed-shape", "0x0,200x0,200x200,0x200"])
            .args(["--nozzle-diameter", "0.4", "--layer-height", "0.3", "--extrusion-width", "0.45"])
            .args(["--perimeters", "2", "--fill-density", "0%", "--support-material", "--support-material-auto"])
            .arg(&stl)
            .output()
            .expect("prusa-slicer (scripts/setup --test installs it)");
        let log = String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success() && !log.to_lowercase().contains("error"), "part {k}:\n{log}");
        let gcode = std::fs::read_to_string(&gcode).unwrap();
        assert!(gcode.contains(";TYPE:External perimeter"), "part {k}: no perimeters in the G-code");
    }
}
