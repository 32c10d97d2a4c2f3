//! Builds the two C++ bridges (OpenVDB, Manifold) with cxx.
//!
//! OpenVDB comes from the system (Debian's libopenvdb-dev). Manifold is built
//! here, as a static library with its TBB parallel backend, from the complete
//! C++ source in the `manifold3d` source distribution on PyPI, which
//! scripts/fetch-manifold downloads to `deps/` (SHA-256 checked there and
//! here); the bridge is compiled against the headers it installs.
//!
//! `cpp/alloc_hook.cc` is a test hook, not a feature: it replaces the global
//! C++ `operator new`/`delete` so that tests can force `std::bad_alloc` in the
//! engines (`SWARMCAST_TEST_CXX_ALLOC_LIMIT=<bytes>`, see the file and
//! tests/engines.rs); unset, it costs one relaxed atomic load per allocation.

use sha2::Digest;
use std::path::{Path, PathBuf};

const MIN_OPENVDB_MAJOR: u32 = 10;
const MANIFOLD_VERSION: &str = "4.0.0";
const MANIFOLD_SDIST: &str = "deps/manifold3d-4.0.0.tar.gz";
const MANIFOLD_SDIST_SHA256: &str = "376129bc33ab3dcbde27ab01b123981765014c1a6681f5a1f5975b308a168ecc";
const BRIDGES: [&str; 2] = ["src/foundation/ffi/vdb.rs", "src/foundation/ffi/manifold.rs"];
const CPP_FILES: [&str; 4] = ["cpp/vdb_bridge.cc", "cpp/vdb_tools.cc", "cpp/manifold_bridge.cc", "cpp/alloc_hook.cc"];
const CPP_HEADERS: [&str; 3] = ["cpp/vdb_bridge.h", "cpp/manifold_bridge.h", "cpp/bridge_result.h"];
const FIX_IT: &str = "run scripts/setup (or: apt-get install cmake ninja-build libopenvdb-dev libboost-dev libtbb-dev)";

fn main() {
    for path in BRIDGES.iter().chain(&CPP_FILES).chain(&CPP_HEADERS) {
        println!("cargo:rerun-if-changed={path}");
    }
    println!("cargo:rerun-if-changed={MANIFOLD_SDIST}");

    check_openvdb(Path::new("/usr/include"));
    let manifold_include = build_manifold();

    cxx_build::bridges(BRIDGES)
        .files(CPP_FILES)
        .std("c++17")
        .opt_level(2)
        .include(&manifold_include)
        .define("MANIFOLD_PAR", "1")
        .flag_if_supported("-Wno-deprecated-declarations")
        .flag_if_supported("-Wno-unused-parameter")
        .compile("swarmcast_bridges");

    // After the bridges, which use it: static libraries resolve left to right.
    println!("cargo:rustc-link-lib=static=manifold");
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

/// Builds Manifold from the checked source distribution into `OUT_DIR`
/// (once per profile; cargo keeps it until build.rs or the archive changes)
/// and returns its installed include folder.
fn build_manifold() -> PathBuf {
    let sdist = Path::new(MANIFOLD_SDIST);
    let bytes = std::fs::read(sdist).unwrap_or_else(|_| {
        panic!("Manifold {MANIFOLD_VERSION}'s source ({MANIFOLD_SDIST}) is missing: run scripts/setup (or scripts/fetch-manifold)")
    });
    let digest: String = sha2::Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
    if digest != MANIFOLD_SDIST_SHA256 {
        panic!("{MANIFOLD_SDIST} has SHA-256 {digest}, expected {MANIFOLD_SDIST_SHA256}: delete it and run scripts/fetch-manifold");
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let source = out.join(format!("manifold3d-{MANIFOLD_VERSION}"));
    if !source.join("CMakeLists.txt").exists() {
        let status = std::process::Command::new("tar")
            .arg("xzf")
            .arg(std::fs::canonicalize(sdist).expect("the archive was just read"))
            .arg("-C")
            .arg(&out)
            .status()
            .unwrap_or_else(|e| panic!("cannot run tar to unpack {MANIFOLD_SDIST}: {e}"));
        if !status.success() {
            panic!("tar could not unpack {MANIFOLD_SDIST} ({status})");
        }
    }
    // The library only: no tests, C or Python bindings, and nothing fetched
    // from the network (TBB is Debian's, pulled in by libopenvdb-dev).
    let installed = cmake::Config::new(&source)
        .generator("Ninja")
        .profile("Release")
        .define("MANIFOLD_PAR", "ON")
        .define("MANIFOLD_TEST", "OFF")
        .define("MANIFOLD_CBIND", "OFF")
        .define("MANIFOLD_PYBIND", "OFF")
        .define("MANIFOLD_DOWNLOADS", "OFF")
        .define("BUILD_SHARED_LIBS", "OFF")
        .define("CMAKE_POSITION_INDEPENDENT_CODE", "ON")
        .build();
    for lib_dir in ["lib", "lib64"] {
        println!("cargo:rustc-link-search=native={}", installed.join(lib_dir).display());
    }
    installed.join("include")
}
