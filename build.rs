//! Builds the two C++ bridges (OpenVDB, Manifold) with cxx.
//!
//! OpenVDB comes from the system (Debian's libopenvdb-dev); Manifold's static
//! library is built and linked by the `manifold-rs` crate, whose vendored
//! headers we compile our own bridge against.
//!
//! `cpp/alloc_hook.cc` is a test hook, not a feature: it replaces the global
//! C++ `operator new`/`delete` so that tests can force `std::bad_alloc` in the
//! engines (`SWARMCAST_TEST_CXX_ALLOC_LIMIT=<bytes>`, see the file and
//! tests/engines.rs); unset, it costs one relaxed atomic load per allocation.

use std::path::{Path, PathBuf};

const MIN_OPENVDB_MAJOR: u32 = 10;
const MANIFOLD_RS_DIR: &str = "manifold-rs-0.7.0";
const BRIDGES: [&str; 2] = ["src/foundation/ffi/vdb.rs", "src/foundation/ffi/manifold.rs"];
const CPP_FILES: [&str; 4] = ["cpp/vdb_bridge.cc", "cpp/vdb_tools.cc", "cpp/manifold_bridge.cc", "cpp/alloc_hook.cc"];
const CPP_HEADERS: [&str; 3] = ["cpp/vdb_bridge.h", "cpp/manifold_bridge.h", "cpp/bridge_result.h"];
const FIX_IT: &str = "run scripts/setup (or: apt-get install cmake ninja-build libopenvdb-dev libboost-dev)";

fn main() {
    for path in BRIDGES.iter().chain(&CPP_FILES).chain(&CPP_HEADERS) {
        println!("cargo:rerun-if-changed={path}");
    }
    println!("cargo:rerun-if-env-changed=SWARMCAST_MANIFOLD_INCLUDE");
    println!("cargo:rerun-if-env-changed=CARGO_HOME");

    check_openvdb(Path::new("/usr/include"));
    let manifold_include = find_manifold_include();

    cxx_build::bridges(BRIDGES)
        .files(CPP_FILES)
        .std("c++17")
        .opt_level(2)
        .include(&manifold_include)
        .flag_if_supported("-Wno-deprecated-declarations")
        .flag_if_supported("-Wno-unused-parameter")
        .compile("swarmcast_bridges");

    for lib in ["openvdb", "tbb", "Imath"] {
        println!("cargo:rustc-link-lib={lib}");
    }
    bundle_viewer();
}

/// report.html's 3D view: `web/viewer.js` and three.js (installed from the
/// npm registry by scripts/setup, `npm ci` in web/) bundled by esbuild into
/// one classic script, `$OUT_DIR/viewer.js`, that the binary carries.
fn bundle_viewer() {
    for path in ["web/viewer.js", "web/package.json", "web/package-lock.json"] {
        println!("cargo:rerun-if-changed={path}");
    }
    let esbuild = Path::new("web/node_modules/.bin/esbuild");
    let three = Path::new("web/node_modules/three/package.json");
    if !esbuild.exists() || !three.exists() {
        panic!("report.html's viewer needs three.js and esbuild from npm: run scripts/setup (or: apt-get install nodejs npm && npm ci --prefix web)");
    }
    println!("cargo:rerun-if-changed=web/node_modules/three/package.json");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("viewer.js");
    let status = std::process::Command::new(esbuild)
        .args(["web/viewer.js", "--bundle", "--minify", "--format=iife", "--legal-comments=eof", "--log-level=warning"])
        .arg("--banner:js=/* swarmcast report viewer, bundled with three.js (MIT License, Copyright 2010-2025 three.js authors) */")
        .arg(format!("--outfile={}", out.display()))
        .status()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", esbuild.display()));
    if !status.success() {
        panic!("esbuild could not bundle web/viewer.js ({status})");
    }
}

fn check_openvdb(include: &Path) {
    let version_h = include.join("openvdb/version.h");
    let text = std::fs::read_to_string(&version_h)
        .unwrap_or_else(|_| panic!("OpenVDB headers not found at {}: {FIX_IT}", version_h.display()));
    let major = text
        .lines()
        .find_map(|l| l.strip_prefix("#define OPENVDB_LIBRARY_MAJOR_VERSION_NUMBER "))
        .and_then(|v| v.trim().parse::<u32>().ok())
        .unwrap_or_else(|| panic!("cannot read the OpenVDB version from {}", version_h.display()));
    if major < MIN_OPENVDB_MAJOR {
        panic!("OpenVDB {major} found, {MIN_OPENVDB_MAJOR} or newer needed: {FIX_IT}");
    }
    if !include.join("boost/version.hpp").exists() {
        panic!("Boost headers (needed by OpenVDB's headers) not found: {FIX_IT}");
    }
}

/// The `manifold/include` folder of the exact manifold-rs version we depend on.
fn find_manifold_include() -> PathBuf {
    if let Ok(dir) = std::env::var("SWARMCAST_MANIFOLD_INCLUDE") {
        return PathBuf::from(dir);
    }
    let cargo_home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))
        .expect("neither CARGO_HOME nor HOME is set");
    let registry = cargo_home.join("registry/src");
    let mut candidates: Vec<PathBuf> = std::fs::read_dir(&registry)
        .into_iter()
        .flatten()
        .flatten()
        .map(|index| index.path().join(MANIFOLD_RS_DIR).join("manifold/include"))
        .filter(|p| p.join("manifold/manifold.h").exists())
        .collect();
    candidates.sort();
    candidates.pop().unwrap_or_else(|| {
        panic!(
            "Manifold headers of {MANIFOLD_RS_DIR} not found under {}; set SWARMCAST_MANIFOLD_INCLUDE",
            registry.display()
        )
    })
}
