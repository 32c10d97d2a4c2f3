//! Classification: MBB, features on canonical shapes, the trained model.

use crate::common::*;
use glam::{DQuat, DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::process::Command;
use swarmcast::foundation::mbb::{minimum_bounding_box, principal_axes_box, MbbParams};
use swarmcast::foundation::mesh::io::{load_model, Unit};
use swarmcast::foundation::mesh::{HygieneParams, Mesh};
use swarmcast::foundation::shapes::families::random_rotation;
use swarmcast::foundation::shapes::{box_mesh, cylinder, prism, thickened_patch};
use swarmcast::stages::classify::{classify_model, element_features, shipped_model, Class, FeatureParams, Features};

fn features(mesh: &Mesh) -> Features {
    let e = element("shape", mesh.clone());
    element_features(e.mesh(), &FeatureParams::default(), "shape").unwrap().0
}

fn rotated(mesh: &Mesh, seed: u64) -> Mesh {
    let q = random_rotation(&mut ChaCha8Rng::seed_from_u64(seed));
    mesh.map_positions(|p| q * p + DVec3::new(123.0, -45.0, 6.0))
}

#[test]
fn rotated_box_has_unit_volume_ratio_and_no_deviation() {
    for seed in 0..5 {
        let b = rotated(&subdivided_box(DVec3::ZERO, DVec3::new(3.0, 1.2, 0.25), 3), seed);
        let f = features(&b);
        assert!((f.volume_ratio - 1.0).abs() < 1e-3, "{f:?}");
        assert!(f.normal_deviation < 1e-6, "{f:?}");
        assert!(f.contour_deviation < 1e-6, "{f:?}");
    }
}

#[test]
fn round_cylinder_is_pi_over_4_with_straight_contours() {
    let c = rotated(&cylinder(DVec3::ZERO, 0.3, 2.5, 256), 11);
    let f = features(&c);
    assert!((f.volume_ratio - PI / 4.0).abs() < 1e-3, "{f:?}");
    assert!(f.contour_deviation < 1e-4, "{f:?}");
}

fn twisted(divisions: u32) -> Mesh {
    let rect = vec![DVec2::new(-0.3, -0.2), DVec2::new(0.3, -0.2), DVec2::new(0.3, 0.2), DVec2::new(-0.3, 0.2)];
    prism(&[rect], 0.0, 3.0, divisions, 90.0, 0.6).unwrap()
}

fn saddle(n: usize) -> Mesh {
    thickened_patch(
        |u, v| DVec3::new(4.0 * u, 3.0 * v, 0.6 * ((2.0 * u - 1.0).powi(2) - (2.0 * v - 1.0).powi(2))),
        n,
        n,
        0.15,
    )
}

fn assert_within_2_percent(a: &Features, b: &Features, what: &str) {
    for (x, y, name) in [
        (a.volume_ratio, b.volume_ratio, "volume ratio"),
        (a.normal_deviation, b.normal_deviation, "normal deviation"),
        (a.contour_deviation, b.contour_deviation, "contour deviation"),
    ] {
        // Relative, except for values that are zero up to rounding.
        let scale = x.abs().max(y.abs());
        if scale > 1e-6 {
            assert!((x - y).abs() <= 0.02 * scale, "{what}: {name} {x} vs {y}");
        }
    }
}

#[test]
fn features_do_not_depend_on_tessellation_or_rotation() {
    let cases: Vec<(&str, Mesh, Mesh)> = vec![
        (
            "box",
            subdivided_box(DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5), 2),
            subdivided_box(DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5), 8),
        ),
        ("cylinder", cylinder(DVec3::ZERO, 0.2, 3.0, 64), cylinder(DVec3::ZERO, 0.2, 3.0, 256)),
        ("twisted column", twisted(40), twisted(160)),
        ("saddle shell", saddle(24), saddle(96)),
    ];
    for (name, coarse, fine) in cases {
        let base = features(&coarse);
        assert_within_2_percent(&base, &features(&fine), &format!("{name} 4× finer"));
        assert_within_2_percent(&base, &features(&rotated(&coarse, 3)), &format!("{name} rotated"));
    }
}

fn brute_force_box_volume(points: &[DVec3], rng: &mut ChaCha8Rng) -> f64 {
    let volume_in = |q: DQuat| {
        let (lo, hi) = points.iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
            let l = q.inverse() * p;
            (lo.min(l), hi.max(l))
        });
        let s = hi - lo;
        s.x * s.y * s.z
    };
    let mut best = (f64::INFINITY, DQuat::IDENTITY);
    for _ in 0..20_000 {
        let q = random_rotation(rng);
        let v = volume_in(q);
        if v < best.0 {
            best = (v, q);
        }
    }
    // Polish by small random rotations.
    let mut step = 0.05;
    while step > 1e-6 {
        let mut improved = false;
        for _ in 0..40 {
            let axis =
                DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                    .normalize();
            let q = DQuat::from_axis_angle(axis, step) * best.1;
            let v = volume_in(q);
            if v < best.0 {
                best = (v, q);
                improved = true;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    best.0
}

#[test]
fn minimum_box_beats_brute_force_pca_and_aabb_and_is_rotation_invariant() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for trial in 0..6 {
        // A random, elongated point cloud.
        let stretch = DVec3::new(rng.random_range(1.0..4.0), rng.random_range(0.5..2.0), rng.random_range(0.2..1.0));
        let q = random_rotation(&mut rng);
        let points: Vec<DVec3> = (0..60)
            .map(|_| {
                q * (DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                    * stretch)
            })
            .collect();
        let ours = minimum_bounding_box(&points, &MbbParams::default()).unwrap();
        let brute = brute_force_box_volume(&points, &mut rng);
        assert!(ours.volume() <= brute * 1.001, "trial {trial}: ours {} vs brute force {brute}", ours.volume());
        let aabb = swarmcast::foundation::mesh::Aabb::around(points.iter().copied()).unwrap().size();
        assert!(ours.volume() <= aabb.x * aabb.y * aabb.z * (1.0 + 1e-12));
        assert!(ours.volume() <= principal_axes_box(&points).unwrap().volume() * (1.0 + 1e-12));
        // Every point is inside the box.
        for p in &points {
            let l = ours.to_local(*p).abs();
            assert!((l - ours.extents / 2.0).max_element() < 1e-9);
        }
        // Rotating the input rotates the box and keeps its volume.
        let r = random_rotation(&mut rng);
        let turned: Vec<DVec3> = points.iter().map(|&p| r * p).collect();
        let again = minimum_bounding_box(&turned, &MbbParams::default()).unwrap();
        assert!((again.volume() - ours.volume()).abs() < 1e-6 * ours.volume(), "trial {trial}");
        assert!((again.extents - ours.extents).abs().max_element() < 1e-6);
    }
}

#[test]
fn minimum_box_beats_pca_on_a_shape_where_pca_fails() {
    // A thin L-shaped plate: principal axes sit diagonally to its edges.
    let l = box_mesh(DVec3::ZERO, DVec3::new(2.0, 0.3, 0.1));
    let mut mesh = l.clone();
    mesh.append(&box_mesh(DVec3::ZERO, DVec3::new(0.3, 2.0, 0.1)));
    let b = minimum_bounding_box(&mesh.positions, &MbbParams::default()).unwrap();
    assert!((b.volume() - 2.0 * 2.0 * 0.1).abs() < 1e-9, "{b:?}");
    let pca = principal_axes_box(&mesh.positions).unwrap();
    assert!(pca.volume() > 1.1 * b.volume(), "PCA box {} vs minimum {}", pca.volume(), b.volume());
}

#[test]
fn every_fixture_element_gets_the_class_its_name_says() {
    let model = load_model(&fixture("sample_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    let classified = classify_model(&model, &shipped_model().model, &FeatureParams::default());
    for (e, c) in model.elements.iter().zip(classified) {
        let c = c.unwrap();
        let expected = e.name().split('_').next().unwrap();
        assert_eq!(c.class.name(), expected, "{}: {:?} {:?}", e.name(), c.probabilities, c.features);
        let p = c.probabilities;
        assert!((p.standard + p.combinatorial + p.custom - 1.0).abs() < 1e-12);
    }
}

#[test]
fn shipped_model_is_reproducible_and_accurate() {
    let dir = scratch("train");
    let out = dir.path("classifier.json");
    // One thread: the committed model was trained with two, the result must not differ.
    let run = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .env("RAYON_NUM_THREADS", "1")
        .args(["train", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let fresh = std::fs::read(&out).unwrap();
    let committed = std::fs::read(root().join("models/classifier.json")).unwrap();
    assert!(fresh == committed, "models/classifier.json differs from a fresh `swarmcast train`");
    let model = shipped_model();
    let t = &model.training;
    assert!(t.samples >= 500, "{t:?}");
    assert!(t.cv_accuracy >= 0.95, "cross-validated accuracy {}", t.cv_accuracy);
    assert!(t.holdout_accuracy >= 0.90, "hold-out accuracy {}", t.holdout_accuracy);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains("10-fold cross-validation on 600 elements") && stdout.contains("hold-out set of 300 elements"),
        "{stdout}"
    );
    assert_eq!(model.samples.len(), t.samples);
    assert_eq!(model.samples.iter().filter(|s| s.class == Class::Custom).count(), 200);
}

#[test]
fn naive_bayes_matches_scikit_learn() {
    let model = shipped_model();
    let dir = scratch("sklearn");
    let data = dir.path("samples.json");
    let inputs: Vec<(usize, [f64; 3])> = model
        .samples
        .iter()
        .map(|s| (s.class as usize, swarmcast::stages::classify::model_input(&s.features)))
        .collect();
    std::fs::write(&data, serde_json::to_string(&inputs).unwrap()).unwrap();
    let script = r#"
import json, sys
import numpy as np
from sklearn.naive_bayes import GaussianNB
rows = json.load(open(sys.argv[1]))
y = np.array([r[0] for r in rows]); x = np.array([r[1] for r in rows])
nb = GaussianNB(var_smoothing=1e-9).fit(x, y)
probe = x[::7] * 1.01
print(json.dumps({"mean": nb.theta_.tolist(), "var": nb.var_.tolist(), "prior": nb.class_prior_.tolist(),
                  "probe": probe.tolist(), "proba": nb.predict_proba(probe).tolist()}))
"#;
    let out = Command::new("python3").args(["-c", script, data.to_str().unwrap()]).output().unwrap();
    assert!(
        out.status.success(),
        "scikit-learn failed (run scripts/setup --test): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let nb = &model.model;
    for c in 0..3 {
        assert!((nb.log_prior[c].exp() - r["prior"][c].as_f64().unwrap()).abs() < 1e-12);
        for j in 0..3 {
            assert!((nb.mean[c][j] - r["mean"][c][j].as_f64().unwrap()).abs() < 1e-10);
            let v = r["var"][c][j].as_f64().unwrap();
            assert!((nb.variance[c][j] - v).abs() < 1e-10 * v.max(1e-12), "{c} {j}: {} vs {v}", nb.variance[c][j]);
        }
    }
    for (x, p) in r["probe"].as_array().unwrap().iter().zip(r["proba"].as_array().unwrap()) {
        let x: Vec<f64> = x.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let ours = nb.predict_proba(&x);
        for c in 0..3 {
            assert!((ours[c] - p[c].as_f64().unwrap()).abs() < 1e-9, "{x:?}: {ours:?} vs {p}");
        }
    }
}

#[test]
fn classify_command_writes_report_coloured_model_and_plot() {
    let dir = scratch("classify_cli");
    let out_dir = dir.path("out");
    let run = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args(["classify", fixture("sample_model.obj").to_str().unwrap(), "--out", out_dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("classification.json")).unwrap()).unwrap();
    let elements = report["elements"].as_array().unwrap();
    assert_eq!(elements.len(), 13);
    for e in elements {
        for key in ["name", "class", "probabilities", "features", "mbb"] {
            assert!(e.get(key).is_some(), "{key}");
        }
        for key in ["standard", "combinatorial", "custom"] {
            assert!(e["probabilities"][key].is_f64());
        }
        for key in ["volume_ratio", "normal_deviation", "contour_deviation"] {
            assert!(e["features"][key].is_f64());
        }
        for key in ["center", "axes", "extents"] {
            assert!(e["mbb"].get(key).is_some());
        }
    }
    let obj = std::fs::read_to_string(out_dir.join("classified_model.obj")).unwrap();
    assert!(
        obj.contains("mtllib classified_model.mtl")
            && obj.contains("usemtl custom")
            && obj.contains("usemtl combinatorial")
    );
    let mtl = std::fs::read_to_string(out_dir.join("classified_model.mtl")).unwrap();
    assert!(mtl.contains("newmtl standard") && mtl.contains("Kd"));
    // The coloured model reads back as the same 13 elements.
    let back = load_model(&out_dir.join("classified_model.obj"), Unit::M, &HygieneParams::default()).unwrap();
    assert_eq!(back.elements.len(), 13);
    let png = std::fs::read(out_dir.join("feature_space.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 1800, "width");
    // Same command again: byte-identical outputs, old folder replaced.
    let first = std::fs::read(out_dir.join("classification.json")).unwrap();
    let again = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args(["classify", fixture("sample_model.obj").to_str().unwrap(), "--out", out_dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(again.status.success());
    assert_eq!(std::fs::read(out_dir.join("classification.json")).unwrap(), first);
    assert_eq!(std::fs::read(out_dir.join("feature_space.png")).unwrap(), png);
}

#[test]
fn classify_refuses_a_folder_it_did_not_write_and_bad_models() {
    let dir = scratch("classify_refuse");
    let mine = dir.path("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "precious").unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args(["classify", fixture("sample_model.obj").to_str().unwrap(), "--out", mine.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("was not written by swarmcast") && stderr.contains("hint: choose another --out"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(mine.join("notes.txt")).unwrap(), "precious");
    let bad = dir.path("bad.json");
    std::fs::write(&bad, "{\"not\": 1}").unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args([
            "classify",
            fixture("sample_model.obj").to_str().unwrap(),
            "--out",
            dir.path("o").to_str().unwrap(),
            "--model",
            bad.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("not a swarmcast classifier"));
    assert!(!dir.path("o").exists(), "nothing written on failure");
    let run = Command::new(env!("CARGO_BIN_EXE_swarmcast"))
        .args(["classify", fixture("bad/open_mesh.obj").to_str().unwrap(), "--out", dir.path("o").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1));
    assert!(!dir.path("o").exists(), "nothing written on failure");
}
