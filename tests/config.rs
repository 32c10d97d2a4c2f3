//! One configuration for every command: the file `config --print-defaults`
//! writes is accepted by every command; `modularize` and `run` judge the
//! same modules alike, `print` and `run` name print files alike, `classify`
//! and `run` write the same classification keys; a classifier or config of
//! the wrong shape is an error naming the file and the field.

use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn swarmcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarmcast")).args(args).output().expect("run swarmcast")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

fn keys(v: &Value) -> Vec<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

#[test]
fn every_command_accepts_the_printed_defaults_unchanged() {
    let dir = scratch("config_defaults");
    let defaults = swarmcast(&["config", "--print-defaults"]);
    assert!(defaults.status.success(), "{}", text(&defaults));
    let file = dir.path("swarmcast.toml");
    std::fs::write(&file, &defaults.stdout).unwrap();
    let printed = model_of(&dir, "column.obj", &["custom_column_twisted_01"]);
    let standard = model_of(&dir, "wall.obj", &["standard_wall_01"]);
    let element = "custom_column_twisted_01";
    let out = |name: &str| dir.path(name).to_str().unwrap().to_string();
    let (cluster_out, run_out) = (out("cluster"), out("run"));
    let commands: Vec<Vec<String>> = vec![
        vec!["classify".into(), s(&printed).into(), "--out".into(), out("classify")],
        vec!["analyse".into(), s(&printed).into(), "--element".into(), element.into(), "--out".into(), out("analyse")],
        vec![
            "cluster".into(),
            s(&printed).into(),
            "--element".into(),
            element.into(),
            "--out".into(),
            cluster_out.clone(),
        ],
        vec![
            "modularize".into(),
            s(&printed).into(),
            "--element".into(),
            element.into(),
            "--out".into(),
            out("modularize"),
        ],
        vec!["print".into(), format!("{cluster_out}/modules/module_0.obj"), "--out".into(), out("print")],
        vec!["run".into(), s(&standard).into(), "--out".into(), run_out],
    ];
    for mut args in commands {
        args.extend(["--config".to_string(), s(&file).to_string()]);
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = swarmcast(&argv);
        assert!(o.status.success(), "{argv:?}: {}", text(&o));
        // The same file, printed back by the command itself.
        let again = swarmcast(&[argv[0], "--config", s(&file), "--print-config"]);
        assert!(again.status.success(), "{} --print-config: {}", argv[0], text(&again));
        assert_eq!(again.stdout, defaults.stdout, "{} --print-config differs from the defaults", argv[0]);
    }
    // The run folder's swarmcast.toml is that same file.
    assert_eq!(std::fs::read(dir.path("run/swarmcast.toml")).unwrap(), defaults.stdout);
}

#[test]
fn modularize_print_and_classify_agree_with_run() {
    let dir = scratch("config_agree");
    let config = dir.path("small.toml");
    std::fs::write(&config, small_config(5, 2)).unwrap();
    let element = "custom_column_twisted_01";
    let model = model_of(&dir, "column.obj", &[element]);
    let run_out = dir.path("run");
    let o = swarmcast(&["run", s(&model), "--out", s(&run_out), "--config", s(&config)]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", text(&o));
    let m_out = dir.path("modularize");
    let o = swarmcast(&["modularize", s(&model), "--element", element, "--out", s(&m_out), "--config", s(&config)]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", text(&o));

    // The same modules, judged alike.
    let run_row = json(&run_out.join("elements").join(element).join("report.json"));
    let m_row = json(&m_out.join("report.json"));
    let (a, b) = (run_row["modules"].as_array().unwrap(), m_row["modules"].as_array().unwrap());
    assert_eq!(a.len(), b.len());
    assert!(!a.is_empty());
    for (x, y) in a.iter().zip(b) {
        for key in ["id", "volume_m3", "mass_kg", "dimensions_m", "within_limits", "neighbours", "deflection_mean"] {
            assert_eq!(x[key], y[key], "module {}: {key}", x["id"]);
        }
    }
    assert_eq!(run_row["run"], m_row["run"]);
    assert_eq!(run_row["partition"], m_row["partition"]);

    // `print` on the run's modules names the files as `run` does.
    let modules: Vec<PathBuf> = (0..a.len())
        .map(|i| run_out.join("elements").join(element).join("modules").join(format!("module_{i}.obj")))
        .collect();
    let p_out = dir.path("print");
    let mut args = vec!["print".to_string()];
    args.extend(modules.iter().map(|p| s(p).to_string()));
    args.extend(["--out", s(&p_out), "--config", s(&config)].map(String::from));
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = swarmcast(&argv);
    assert!(o.status.success(), "{}", text(&o));
    let names = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    };
    let run_print = names(&run_out.join("elements").join(element).join("print"));
    assert_eq!(names(&p_out.join("print")), run_print);
    // Two files per module, one per formwork part, and the plates' folder.
    let parts: usize = a.iter().map(|x| x["print"]["formwork"]["parts"].as_array().map_or(0, |p| p.len())).sum();
    assert_eq!(run_print.len(), 2 * a.len() + parts + 1);
    assert_eq!(names(&p_out.join("print/plates")), names(&run_out.join("elements").join(element).join("print/plates")));
    // And the same print figures, as `run` reports them.
    let p_report = json(&p_out.join("report.json"));
    for (x, y) in a.iter().zip(p_report["modules"].as_array().unwrap()) {
        assert_eq!(x["print"]["print_path_m"], y["print_path_m"], "module {}", x["id"]);
        // The module read back from its file lists its vertices in another
        // order: sums may differ in the last bits.
        assert_json_close(&x["print"]["formwork"], &y["formwork"], &format!("module {} formwork", x["id"]));
    }

    // `classify` writes the classification as `run` does.
    let c_out = dir.path("classify");
    let o = swarmcast(&["classify", s(&model), "--out", s(&c_out), "--config", s(&config)]);
    assert!(o.status.success(), "{}", text(&o));
    let (c, r) = (json(&c_out.join("classification.json")), json(&run_out.join("classification.json")));
    assert_eq!(keys(&c), keys(&r));
    assert_eq!(keys(&c), ["classifier", "elements", "file"]);
    assert_eq!(keys(&c["elements"][0]), keys(&r["elements"][0]));
    assert_eq!(c["elements"], r["elements"]);
    for f in ["classified_model.obj", "classified_model.mtl", "classified_model.png", "feature_space.png"] {
        assert!(c_out.join(f).is_file() && run_out.join(f).is_file(), "{f}");
    }
}

#[test]
fn classifier_and_config_of_the_wrong_shape_name_the_file_and_the_field() {
    let dir = scratch("config_bad");
    let model = model_of(&dir, "wall.obj", &["standard_wall_01"]);
    let shipped: Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("models/classifier.json")).unwrap()).unwrap();

    let mut missing = shipped.clone();
    missing["model"].as_object_mut().unwrap().remove("variance");
    let mut short = shipped.clone();
    short["model"]["mean"][1].as_array_mut().unwrap().pop();
    for (name, bad, field) in [("missing.json", missing, "variance"), ("short.json", short, "mean")] {
        let path = dir.path(name);
        std::fs::write(&path, serde_json::to_string(&bad).unwrap()).unwrap();
        let out = dir.path(&format!("out_{name}"));
        let o = swarmcast(&["classify", s(&model), "--model", s(&path), "--out", s(&out)]);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        let message = String::from_utf8_lossy(&o.stderr);
        assert!(message.contains(name) && message.contains(field), "{name}: {message}");
        assert!(!out.exists());
        // The same file named in a configuration, under `run`.
        let config = dir.path(&format!("{name}.toml"));
        std::fs::write(&config, format!("[classify]\nclassifier = \"{name}\"\n")).unwrap();
        let out = dir.path(&format!("run_{name}"));
        let o = swarmcast(&["run", s(&model), "--config", s(&config), "--out", s(&out)]);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        let message = String::from_utf8_lossy(&o.stderr);
        assert!(message.contains(name) && message.contains(field), "run, {name}: {message}");
        assert!(!out.exists());
    }

    let config = dir.path("wrong_type.toml");
    std::fs::write(&config, "[voxel]\nvoxel_size = \"fine\"\n").unwrap();
    for command in [vec!["run", s(&model)], vec!["classify", s(&model)], vec!["cluster", s(&model), "--element", "w"]] {
        let out = dir.path(&format!("wrong_{}", command[0]));
        let mut argv = command.clone();
        argv.extend(["--config", s(&config), "--out", s(&out)]);
        let o = swarmcast(&argv);
        assert_eq!(o.status.code(), Some(1), "{argv:?}: {}", text(&o));
        let message = String::from_utf8_lossy(&o.stderr);
        assert!(message.contains("wrong_type.toml") && message.contains("voxel_size"), "{argv:?}: {message}");
        assert!(!out.exists());
    }
}

/// `a` and `b` alike, numbers within 1e-9 relative.
fn assert_json_close(a: &serde_json::Value, b: &serde_json::Value, what: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-12), "{what}: {x} against {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{what}");
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                assert_json_close(u, v, &format!("{what}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{what}");
            for (k, u) in x {
                assert_json_close(u, &y[k], &format!("{what}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{what}"),
    }
}

#[test]
fn formwork_settings_that_would_hang_or_make_no_parts_are_refused() {
    use swarmcast::app::config::Config;
    for (toml, key) in [
        ("[print.formwork]\nbolt_spacing_m = 0.0", "print.formwork.bolt_spacing_m"),
        ("[print.formwork]\nmax_parts = 0", "print.formwork.max_parts"),
        ("[print.formwork]\ndraft_angle_deg = 95.0", "print.formwork.draft_angle_deg"),
        ("[print.formwork]\nflange_width_m = -0.01", "print.formwork.flange_width_m"),
        ("[print.formwork]\nsample_spacing_m = 0.0", "print.formwork.sample_spacing_m"),
    ] {
        let e = Config::from_toml(toml).and_then(|c| c.validate()).err().unwrap_or_else(|| panic!("{toml}: accepted"));
        assert!(e.contains(key), "{toml}: {e}");
    }
    assert!(Config::from_toml("[print.formwork]\nparts = 1\nflange_width_m = 0.0").and_then(|c| c.validate()).is_ok());
}

/// A printer profile sets its keys (printer, formwork wall, module limit)
/// between the defaults and what the file and the command line give;
/// `--printer` on the command line wins over the file's profile, a key
/// either gives wins over both; an unknown name is an error naming where it
/// came from and the profiles there are.
#[test]
fn a_printer_profile_sets_its_keys_under_those_given() {
    use swarmcast::app::config::{Config, Override};
    let pellet = Config::from_toml("[print.printer]\nprofile = \"large-format-pellet\"").unwrap();
    let p = pellet.print.printer;
    assert_eq!((p.extrusion_width_m, p.layer_height_m, p.walls, p.speed_m_s), (0.006, 0.003, 1, 0.12));
    assert_eq!(p.material_density_kg_m3, 1270.0);
    assert_eq!(pellet.print.shell.wall_thickness_m, 0.012);
    // The 1.5 m side of its 2 × 2 × 1.5 m volume less two 12 mm walls.
    assert!((pellet.agents.limits.max_dimension_m - 1.476).abs() < 1e-12);
    assert_eq!(Config::default(), pellet, "no profile named: the default printer's");
    let filament = Config::from_toml("[print.printer]\nprofile = \"large-format-filament\"").unwrap();
    assert_eq!(filament.print.printer, swarmcast::stages::print::PrinterProfile::LargeFormatFilament.printer());
    assert!((filament.agents.limits.max_dimension_m - 0.999).abs() < 1e-12);

    let given = "[print.printer]\nprofile = \"desktop-fdm\"\nwalls = 3\n[agents.limits]\nmax_dimension_m = 0.15\n";
    let desktop = Config::from_toml(given).unwrap();
    assert_eq!((desktop.print.printer.extrusion_width_m, desktop.print.printer.walls), (0.00045, 3));
    assert_eq!(desktop.agents.limits.max_dimension_m, 0.15);

    let dir = scratch("config_profile");
    let file = dir.path("swarmcast.toml");
    std::fs::write(&file, given).unwrap();
    let cli = [
        Override::new("print.printer.profile", "large-format-pellet").unwrap(),
        Override::new("print.printer.speed_m_s", 0.2).unwrap(),
    ];
    let both = Config::load(Some(&file), &cli).unwrap();
    let p = both.print.printer;
    assert_eq!(p.profile.map(|p| p.name()), Some("large-format-pellet"));
    assert_eq!((p.extrusion_width_m, p.walls, p.speed_m_s), (0.006, 3, 0.2), "the file's walls, the CLI's speed");
    assert_eq!(both.agents.limits.max_dimension_m, 0.15);
    assert_eq!(both.agents.print.printer, p, "the agents estimate with the same printer");

    std::fs::write(&file, "[print.printer]\nprofile = \"pellet\"\n").unwrap();
    let e = Config::load(Some(&file), &[]).unwrap_err().to_string();
    assert!(e.contains(s(&file)) && e.contains("`pellet`") && e.contains("large-format-pellet"), "{e}");

    let r = swarmcast(&["run", "--printer", "desktop-fdm", "--print-config"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let printed = String::from_utf8_lossy(&r.stdout);
    assert!(printed.contains("profile = \"desktop-fdm\"") && printed.contains("max_dimension_m = 0.204"), "{printed}");
    let r = swarmcast(&["run", "--printer", "pellet", "--print-config"]);
    assert!(!r.status.success());
}
