//! Readers that never panic: a seeded, bounded property test of the OBJ,
//! STL and PLY readers (and of hygiene after them), of the configuration
//! loader (`Config::from_toml`, `Override`) and of the classifier loader
//! (`ModelFile::from_json`), over mutated and random inputs: truncations, bit
//! flips, inserted, deleted and repeated ranges, numbers replaced by NaN,
//! infinities and huge integers, face corners with texture and normal
//! indices, byte-order marks, NUL bytes, UTF-16, declared counts from 0 to
//! 2⁶⁴ − 1, properties removed, random bytes and keyword soup.
//!
//! Every case runs on a worker thread under `catch_unwind`, with a time
//! limit per case, so a panic or a hang fails the test; every error must be
//! a non-empty message naming the file; random bytes must be called "not a
//! text OBJ" / "not an STL" / "not a PLY"; a mesh that reads must be at most
//! linear in the input's size (the memory proxy). The number of cases is
//! printed (`--nocapture` shows it).
//!
//! `SWARMCAST_FUZZ_CASES=N` runs N cases per target (mesh files, configs,
//! classifiers) instead of the default; `SWARMCAST_FUZZ_SEED=S` changes the
//! seed. A failing input is written to `$CARGO_TARGET_TMPDIR/readers_fuzz/`
//! (its path is in the failure message) for reproduction.

use crate::common::*;
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use swarmcast::app::config::{Config, Override};
use swarmcast::foundation::mesh::io::{
    model_from_raw, read_raw_bytes, write_obj, write_ply, write_stl, Format, ObjGroup, Unit,
};
use swarmcast::foundation::mesh::{HygieneParams, Mesh, VertexScalar};
use swarmcast::foundation::shapes::{bad_fixtures, box_mesh, cylinder};
use swarmcast::stages::classify::ModelFile;

/// Mesh cases that read, and of those the ones hygiene accepted.
static READ: AtomicUsize = AtomicUsize::new(0);
static ACCEPTED: AtomicUsize = AtomicUsize::new(0);
/// IFC cases that read, and of those the elements with geometry.
static IFC_READ: AtomicUsize = AtomicUsize::new(0);
static IFC_ELEMENTS: AtomicUsize = AtomicUsize::new(0);

/// Longest a single case may take before it counts as a hang.
const CASE_TIME: Duration = Duration::from_secs(5);
/// Most triangles a mesh that reads is also put through hygiene with.
const HYGIENE_TRIANGLES: usize = 50_000;

fn cases(default: usize) -> usize {
    std::env::var("SWARMCAST_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn rng(salt: u64) -> ChaCha8Rng {
    let seed = std::env::var("SWARMCAST_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(2024u64);
    ChaCha8Rng::seed_from_u64(seed ^ salt)
}

/// One input and what its outcome must satisfy.
struct Case {
    /// File name (its extension is the format).
    name: String,
    bytes: Vec<u8>,
    /// Pure random bytes: the message must say the file is not of its format.
    random: bool,
}

/// Runs `check` on every case on a worker thread, each under
/// `catch_unwind` and [`CASE_TIME`]; returns the number of cases run.
/// Panics (failing the test) at the first violation, after writing the
/// input to the failure folder.
fn run_cases<T: Send + Sync + ?Sized + 'static>(
    target: &str,
    inputs: impl Iterator<Item = Arc<T>>,
    check: fn(&T) -> Result<(), String>,
    save: fn(&T) -> (String, Vec<u8>),
) -> usize {
    let (job_tx, job_rx) = mpsc::channel::<Arc<T>>();
    let (done_tx, done_rx) = mpsc::channel::<Result<(), String>>();
    std::thread::Builder::new()
        .name(format!("fuzz {target}"))
        .spawn(move || {
            for job in job_rx {
                let outcome = catch_unwind(AssertUnwindSafe(|| check(&job))).unwrap_or_else(|payload| {
                    let text = payload
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default();
                    Err(format!("panicked: {text}"))
                });
                if done_tx.send(outcome).is_err() {
                    return;
                }
            }
        })
        .expect("spawn the fuzz worker");
    let mut count = 0;
    for input in inputs {
        job_tx.send(input.clone()).expect("the worker runs");
        let failure = match done_rx.recv_timeout(CASE_TIME) {
            Ok(Ok(())) => None,
            Ok(Err(why)) => Some(why),
            Err(_) => Some(format!("no answer within {CASE_TIME:?} (a hang or unbounded work)")),
        };
        if let Some(why) = failure {
            let (name, bytes) = save(&input);
            let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("readers_fuzz");
            std::fs::create_dir_all(&dir).unwrap();
            let file = dir.join(&name);
            std::fs::write(&file, &bytes).unwrap();
            panic!("{target} case {count} ({name}, {} bytes, saved as {}): {why}", bytes.len(), file.display());
        }
        count += 1;
    }
    count
}

// ---------------------------------------------------------------------------
// Mesh files.

fn format_of(name: &str) -> Format {
    Format::of(Path::new(name)).expect("a mesh extension")
}

/// Every error names the file and says something; a mesh that reads is
/// linear in the input; random bytes are named as not of the format.
fn check_mesh(case: &Case) -> Result<(), String> {
    let path = Path::new("fuzz").join(&case.name);
    let shown = path.display().to_string();
    let format = format_of(&case.name);
    let named = |message: String| {
        if message.trim().is_empty() || !message.contains(&shown) || message.trim() == format!("{shown}:") {
            Err(format!("message does not name the file or says nothing: {message:?}"))
        } else {
            Ok(message)
        }
    };
    match read_raw_bytes(&path, &case.bytes, format, Unit::M) {
        Err(e) => {
            let message = named(e.to_string())?;
            if case.random {
                let wording = match format {
                    Format::Obj => "not a text OBJ file",
                    Format::Stl => "not an STL file swarmcast can read",
                    Format::Ply => "not a PLY file",
                    Format::Ifc => "not a",
                };
                if !message.contains(wording) {
                    return Err(format!("random bytes, but the message does not say '{wording}': {message}"));
                }
                // And where the file stops making sense.
                let located = match format {
                    Format::Obj => message.contains("byte ") || message.contains("UTF-16"),
                    Format::Stl => message.contains("bytes 80–83") || message.contains("too short"),
                    Format::Ply => message.contains("does not start with the line 'ply'"),
                    Format::Ifc => message.contains("byte ") || message.contains("ISO-10303-21"),
                };
                if !located {
                    return Err(format!("random bytes, but the message does not say where: {message}"));
                }
            }
            Ok(())
        }
        Ok(raw) => {
            if case.random {
                return Err(format!("random bytes read as {} elements", raw.len()));
            }
            let positions: usize = raw.iter().map(|r| r.mesh.positions.len()).sum();
            let triangles: usize = raw.iter().map(|r| r.mesh.triangles.len()).sum();
            let scalars: usize = raw.iter().flat_map(|r| &r.mesh.scalars).map(|s| s.values.len()).sum();
            let held = positions * 24 + triangles * 12 + scalars * 8 + raw.len() * 64;
            let bound = 64 * case.bytes.len() + 4096;
            if held > bound {
                return Err(format!(
                    "{} input bytes gave {positions} positions, {triangles} triangles and {scalars} scalar values \
                     ({held} bytes, over {bound})",
                    case.bytes.len()
                ));
            }
            READ.fetch_add(1, Ordering::Relaxed);
            if triangles <= HYGIENE_TRIANGLES {
                match model_from_raw(&path, raw, &HygieneParams::default()) {
                    Err(e) => {
                        named(e.to_string())?;
                    }
                    Ok(_) => {
                        ACCEPTED.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
            Ok(())
        }
    }
}

fn ascii_stl(name: &str, mesh: &Mesh) -> Vec<u8> {
    let mut text = format!("solid {name}\n");
    for t in 0..mesh.triangles.len() {
        text += "  facet normal 0 0 0\n    outer loop\n";
        for p in mesh.corners(t) {
            text += &format!("      vertex {:e} {:e} {:e}\n", p.x, p.y, p.z);
        }
        text += "    endloop\n  endfacet\n";
    }
    text += &format!("endsolid {name}\n");
    text.into_bytes()
}

fn ascii_ply(mesh: &Mesh) -> Vec<u8> {
    let mut text = format!(
        "ply\nformat ascii 1.0\ncomment fuzz seed\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nproperty double temperature\nelement face {}\nproperty list uchar int vertex_indices\n\
         property uchar flags\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    );
    for (i, p) in mesh.positions.iter().enumerate() {
        text += &format!("{} {} {} {}\n", p.x, p.y, p.z, i as f64 * 0.5);
    }
    for t in &mesh.triangles {
        text += &format!("3 {} {} {} 0\n", t[0], t[1], t[2]);
    }
    text += "0 1\n";
    text.into_bytes()
}

/// Seeds: the bad fixtures, small meshes from the crate's writers in every
/// format, OBJ with texture and normal corners, and prefixes of the sample
/// model.
fn mesh_seeds(rng: &mut ChaCha8Rng) -> Vec<(String, Vec<u8>)> {
    let mut seeds: Vec<(String, Vec<u8>)> =
        bad_fixtures().into_iter().map(|f| (f.file_name.to_string(), f.contents)).collect();
    let dir = scratch("readers_fuzz_seeds");
    let cube = box_mesh(glam::DVec3::ZERO, glam::DVec3::new(2.0, 1.0, 0.5));
    let drum = cylinder(glam::DVec3::new(3.0, 0.0, 0.0), 0.4, 1.0, 12);
    let mut scalar_cube = cube.clone();
    scalar_cube.scalars.push(VertexScalar { name: "deflection".into(), values: (0..8).map(f64::from).collect() });
    let read = |name: &str| std::fs::read(dir.path(name)).unwrap();
    write_obj(
        &dir.path("two.obj"),
        &[
            ObjGroup { name: "cube", mesh: &cube, material: None },
            ObjGroup { name: "drum", mesh: &drum, material: None },
        ],
        None,
    )
    .unwrap();
    write_stl(&dir.path("drum.stl"), &drum).unwrap();
    write_ply(&dir.path("cube.ply"), &scalar_cube, Some(&[[1, 2, 3]; 8])).unwrap();
    seeds.push(("two.obj".into(), read("two.obj")));
    seeds.push(("drum.stl".into(), read("drum.stl")));
    seeds.push(("cube.ply".into(), read("cube.ply")));
    seeds.push(("cube_ascii.stl".into(), ascii_stl("cube", &cube)));
    seeds.push(("cube_ascii.ply".into(), ascii_ply(&cube)));
    // Corners with texture and normal indices, a quad, comments and materials.
    let mut textured = String::from("# textured\nmtllib m.mtl\no textured\nusemtl stone\n");
    for p in &cube.positions {
        textured += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    textured += "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\ns off\n";
    for t in &cube.triangles {
        textured += &format!("f {}/1/1 {}/2/1 {}/3/1\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    textured += "g trailing\n";
    seeds.push(("textured.obj".into(), textured.into_bytes()));
    let sample = std::fs::read(fixture("sample_model.obj")).unwrap();
    for k in 0..6 {
        let mut end = rng.random_range(1..=16 * 1024).min(sample.len());
        if k % 2 == 0 {
            // At a line's end: the elements before read, the last one is open.
            end = sample[..end].iter().rposition(|&b| b == b'\n').map_or(end, |i| i + 1);
        }
        seeds.push((format!("sample_{end}.obj"), sample[..end].to_vec()));
    }
    seeds
}

const NUMBERS: [&str; 24] = [
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "infinity",
    "1e309",
    "-1e309",
    "1e-320",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967295",
    "4294967296",
    "0",
    "-0",
    "-1",
    "1.5",
    "+1",
    "0x10",
    "",
    "1e30",
    "255",
];

const CORNERS: [&str; 14] = [
    "1/-3",
    "1//9223372036854775807",
    "1/9223372036854775807/1",
    "1/2/3/4",
    "/1",
    "1//",
    "-1/-1/-1",
    "0",
    "-9223372036854775808",
    "9223372036854775807",
    "1/x",
    "-1",
    "2//-5",
    "1/1/-9223372036854775808",
];

const OBJ_LINES: [&str; 16] = [
    "vt 0 0",
    "vn 0 0 1",
    "vt",
    "vn nan",
    "l 1 2 3",
    "p 1",
    "usemtl",
    "mtllib",
    "o",
    "g",
    "v 1 2 3 0",
    "v 1 2 3 4 5",
    "v 1 2",
    "f",
    "f 1 2",
    "s 1",
];

const KEYWORDS: [&str; 34] = [
    "v",
    "vt",
    "vn",
    "f",
    "o",
    "g",
    "l",
    "usemtl",
    "solid",
    "facet",
    "normal",
    "outer",
    "loop",
    "vertex",
    "endloop",
    "endfacet",
    "endsolid",
    "ply",
    "format",
    "ascii",
    "binary_little_endian",
    "1.0",
    "element",
    "face",
    "property",
    "list",
    "uchar",
    "int",
    "float",
    "double",
    "vertex_indices",
    "end_header",
    "/",
    "#",
];

/// Byte ranges of the numbers in `bytes` (ASCII digits with sign, point, exponent).
fn number_spans(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let start = if i > 0 && bytes[i - 1] == b'-' { i - 1 } else { i };
            let mut end = i;
            while end < bytes.len() && (bytes[end].is_ascii_alphanumeric() || matches!(bytes[end], b'.' | b'-' | b'+'))
            {
                end += 1;
            }
            spans.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    spans
}

fn replace_range(bytes: &mut Vec<u8>, (start, end): (usize, usize), with: &[u8]) {
    bytes.splice(start..end, with.iter().copied());
}

/// Byte ranges of the lines starting with `word` (a whole first word).
fn lines_starting(bytes: &[u8], word: &str) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = 0;
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        let text = String::from_utf8_lossy(line);
        if text.split_whitespace().next() == Some(word) {
            spans.push((start, start + line.len()));
        }
        start += line.len();
    }
    spans
}

/// One mutation of `bytes`, chosen at random; `other` is another seed for splicing.
fn mutate(rng: &mut ChaCha8Rng, bytes: &mut Vec<u8>, other: &[u8]) {
    let len = bytes.len();
    let at = |rng: &mut ChaCha8Rng| if len == 0 { 0 } else { rng.random_range(0..=len) };
    match rng.random_range(0..19) {
        0 => bytes.truncate(at(rng)),
        1 => {
            for _ in 0..rng.random_range(1..=8) {
                if !bytes.is_empty() {
                    let i = rng.random_range(0..bytes.len());
                    bytes[i] ^= 1 << rng.random_range(0..8);
                }
            }
        }
        2 => {
            let special = [0u8, 0xFF, 0x80, b'\n', b'\r', b' ', b'/', b'-', b'.', b'e', b'9', 0xC3, 0xEF];
            for _ in 0..rng.random_range(1..=4) {
                if !bytes.is_empty() {
                    let i = rng.random_range(0..bytes.len());
                    bytes[i] = if rng.random_bool(0.5) { *special.choose(rng).unwrap() } else { rng.random() };
                }
            }
        }
        3 => {
            let i = at(rng);
            let n = rng.random_range(1..64);
            let insert: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            bytes.splice(i..i, insert);
        }
        4 => {
            let i = at(rng);
            let j = (i + rng.random_range(0..256)).min(bytes.len());
            bytes.drain(i..j);
        }
        5 => {
            // Repeat a range (up to 4 KB) somewhere else.
            let i = at(rng);
            let j = (i + rng.random_range(0..4096)).min(bytes.len());
            let copy = bytes[i..j].to_vec();
            let k = at(rng).min(bytes.len());
            bytes.splice(k..k, copy);
        }
        6 | 7 => {
            let spans = number_spans(bytes);
            for _ in 0..rng.random_range(1..=3) {
                let spans = number_spans(bytes);
                if let Some(&span) = spans.choose(rng) {
                    replace_range(bytes, span, NUMBERS.choose(rng).unwrap().as_bytes());
                }
            }
            if spans.is_empty() {
                let i = at(rng);
                bytes.splice(i..i, NUMBERS.choose(rng).unwrap().bytes());
            }
        }
        8 => {
            // OBJ face corners of every form, and lines swarmcast skips.
            let faces = lines_starting(bytes, "f");
            if let (Some(&(s, e)), true) = (faces.choose(rng), rng.random_bool(0.7)) {
                let n = rng.random_range(0..6);
                let line: Vec<&str> = (0..n).map(|_| *CORNERS.choose(rng).unwrap()).collect();
                replace_range(bytes, (s, e), format!("f {}\n", line.join(" ")).as_bytes());
            } else {
                let i = at(rng);
                let line = format!("\n{}\n", OBJ_LINES.choose(rng).unwrap());
                bytes.splice(i..i, line.bytes());
            }
        }
        9 => {
            let prefix: &[u8] = match rng.random_range(0..4) {
                0 => b"\xEF\xBB\xBF",
                1 => b"\xFF\xFE",
                2 => b"solid",
                _ => b"ply\n",
            };
            bytes.splice(0..0, prefix.iter().copied());
        }
        10 => {
            let i = at(rng);
            let nuls = vec![0u8; rng.random_range(1..16)];
            bytes.splice(i..i, nuls);
        }
        11 => {
            // As UTF-16, little- or big-endian, with or without a mark.
            let text = String::from_utf8_lossy(bytes).into_owned();
            let big = rng.random_bool(0.5);
            let mut out: Vec<u8> = match (rng.random_bool(0.5), big) {
                (true, false) => vec![0xFF, 0xFE],
                (true, true) => vec![0xFE, 0xFF],
                _ => Vec::new(),
            };
            for unit in text.encode_utf16() {
                out.extend(if big { unit.to_be_bytes() } else { unit.to_le_bytes() });
            }
            *bytes = out;
        }
        12 => {
            // A binary STL's triangle count: 0, 1, the true one ± 1, u32::MAX, random.
            if bytes.len() >= 84 {
                let real = ((bytes.len() - 84) / 50) as u32;
                let count =
                    *[0, 1, real.wrapping_sub(1), real.wrapping_add(1), u32::MAX, rng.random()].choose(rng).unwrap();
                bytes[80..84].copy_from_slice(&count.to_le_bytes());
            }
        }
        13 => {
            // PLY element counts.
            let elements = lines_starting(bytes, "element");
            if let Some(&(s, e)) = elements.choose(rng) {
                let line = String::from_utf8_lossy(&bytes[s..e]).into_owned();
                let name = line.split_whitespace().nth(1).unwrap_or("vertex").to_string();
                let count = *["18446744073709551615", "4294967296", "1000000000", "-1", "0", "nan", "1e3", "2"]
                    .choose(rng)
                    .unwrap();
                replace_range(bytes, (s, e), format!("element {name} {count}\n").as_bytes());
            }
        }
        14 => {
            // PLY elements without properties, and properties removed or retyped.
            let header_end = lines_starting(bytes, "end_header");
            let properties = lines_starting(bytes, "property");
            match rng.random_range(0..3) {
                0 => {
                    if let Some(&(s, _)) = header_end.first() {
                        let name = ["face", "junk", "vertex", "edge"].choose(rng).unwrap();
                        let count = ["18446744073709551615", "1000000", "1"].choose(rng).unwrap();
                        bytes.splice(s..s, format!("element {name} {count}\n").bytes());
                    }
                }
                1 => {
                    if let Some(&span) = properties.choose(rng) {
                        replace_range(bytes, span, b"");
                    }
                }
                _ => {
                    if let Some(&span) = properties.choose(rng) {
                        let line = [
                            "property list uchar int vertex_indices",
                            "property list float int vertex_indices",
                            "property list double double vertex_indices",
                            "property list uchar uchar vertex_indices",
                            "property list int int junk",
                            "property double x",
                            "property char y",
                            "property quad z",
                            "property list uchar int x",
                        ]
                        .choose(rng)
                        .unwrap();
                        replace_range(bytes, span, format!("{line}\n").as_bytes());
                    }
                }
            }
        }
        15 => {
            // PLY list counts in an ASCII body (the first number of a face row),
            // or the format switched.
            let formats = lines_starting(bytes, "format");
            if let (Some(&span), true) = (formats.first(), rng.random_bool(0.3)) {
                let format = ["ascii", "binary_little_endian", "binary_big_endian"].choose(rng).unwrap();
                replace_range(bytes, span, format!("format {format} 1.0\n").as_bytes());
            } else {
                let rows = lines_starting(bytes, "3");
                if let Some(&(s, _)) = rows.choose(rng) {
                    let count = ["0", "2", "1025", "nan", "255", "1e30", "-3"].choose(rng).unwrap();
                    replace_range(bytes, (s, s + 1), count.as_bytes());
                }
            }
        }
        16 | 17 => {
            // Geometry that still parses: a coordinate moved, copied from
            // another (collapsing or pinching), or made NaN, huge or tiny.
            if bytes.len() >= 134 && (bytes.len() - 84) % 50 == 0 && !bytes.starts_with(b"ply") {
                let record = rng.random_range(0..(bytes.len() - 84) / 50);
                let at = 84 + record * 50 + 12 + rng.random_range(0..9) * 4;
                let from = 84 + rng.random_range(0..(bytes.len() - 84) / 50) * 50 + 12 + rng.random_range(0..9) * 4;
                let value = match rng.random_range(0..6) {
                    0 => f32::NAN,
                    1 => f32::INFINITY,
                    2 => 1e30,
                    3 => 1e-40,
                    4 => f32::from_le_bytes(bytes[from..from + 4].try_into().unwrap()) + 1e-7,
                    _ => f32::from_le_bytes(bytes[from..from + 4].try_into().unwrap()),
                };
                bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
            } else {
                let spans = number_spans(bytes);
                if let (Some(&span), Some(&from)) = (spans.choose(rng), spans.choose(rng)) {
                    let with = match rng.random_range(0..3) {
                        0 => bytes[from.0..from.1].to_vec(),
                        1 => format!("{}", rng.random_range(-3.0..3.0f64)).into_bytes(),
                        _ => rng.random_range(0..12).to_string().into_bytes(),
                    };
                    replace_range(bytes, span, &with);
                }
            }
        }
        _ => {
            // A prefix of this and a suffix of another.
            let i = at(rng);
            let j = if other.is_empty() { 0 } else { rng.random_range(0..other.len()) };
            bytes.truncate(i);
            bytes.extend_from_slice(&other[j..]);
        }
    }
}

fn random_case(rng: &mut ChaCha8Rng, n: usize) -> Case {
    let ext = *["obj", "stl", "ply"].choose(rng).unwrap();
    let (bytes, random) = match rng.random_range(0..3) {
        0 => ((0..rng.random_range(64..4096)).map(|_| rng.random()).collect(), true),
        1 => ((0..rng.random_range(1..2000)).map(|_| rng.random_range(0x20u8..0x7F)).collect(), false),
        _ => {
            let mut text = String::new();
            for _ in 0..rng.random_range(1..400) {
                match rng.random_range(0..4) {
                    0 => text += KEYWORDS.choose(rng).unwrap(),
                    1 => text += NUMBERS.choose(rng).unwrap(),
                    2 => text += &rng.random_range(-5..20).to_string(),
                    _ => text.push('\n'),
                }
                text.push(if rng.random_bool(0.8) { ' ' } else { '\n' });
            }
            (text.into_bytes(), false)
        }
    };
    Case { name: format!("random_{n}.{ext}"), bytes, random }
}

/// Cases that once panicked or hung, run first.
fn regressions() -> Vec<Case> {
    let case = |name: &str, bytes: &[u8]| Case { name: name.into(), bytes: bytes.to_vec(), random: false };
    vec![
        // tobj's texture and normal indices overflowed.
        case("texture_index.obj", b"v 0 0 0\nvt 0 0\nf 1/-3 1/-3 1/-3\n"),
        case("normal_index.obj", b"v 0 0 0\nvn 0 0 1\nf 1//9223372036854775807 1//1 1//1\n"),
        // PLY elements without properties looped over their count.
        case("faces_of_nothing.ply", b"ply\nformat ascii 1.0\nelement face 18446744073709551615\nend_header\n"),
        case("junk_of_nothing.ply", b"ply\nformat ascii 1.0\nelement junk 18446744073709551615\nend_header\n"),
        case(
            "binary_of_nothing.ply",
            b"ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\nproperty float y\n\
property float z\nelement junk 18446744073709551615\nend_header\n",
        ),
    ]
}

#[test]
fn mesh_readers_never_panic_on_mutated_or_random_files() {
    let start = Instant::now();
    let mut rng = rng(1);
    let seeds = mesh_seeds(&mut rng);
    // The bad fixtures come first.
    let bad = bad_fixtures().len();
    let total = cases(25_000);
    let mut n = 0;
    let generated = std::iter::from_fn(move || {
        if n >= total {
            return None;
        }
        n += 1;
        if rng.random_bool(0.2) {
            return Some(random_case(&mut rng, n));
        }
        // Mostly the files that read, so that mutations reach deep.
        let (name, bytes) = if rng.random_bool(0.7) { &seeds[bad..] } else { &seeds[..bad] }.choose(&mut rng).unwrap();
        let other = &seeds.choose(&mut rng).unwrap().1;
        let mut bytes = bytes.clone();
        let mutations = if rng.random_bool(0.6) { 1 } else { rng.random_range(2..=4) };
        for _ in 0..mutations {
            mutate(&mut rng, &mut bytes, other);
        }
        // Mostly the seed's format; sometimes another reader gets it.
        let ext = if rng.random_bool(0.85) {
            name.rsplit('.').next().unwrap().to_string()
        } else {
            ["obj", "stl", "ply"].choose(&mut rng).unwrap().to_string()
        };
        Some(Case { name: format!("case_{n}.{ext}"), bytes, random: false })
    });
    let save = |c: &Case| (c.name.clone(), c.bytes.clone());
    let ran = run_cases("mesh", regressions().into_iter().chain(generated).map(Arc::new), check_mesh, save);
    eprintln!(
        "readers_fuzz: {ran} mesh-file cases ({} read, {} passed hygiene), no panic, hang or unbounded output ({:.1?})",
        READ.load(Ordering::Relaxed),
        ACCEPTED.load(Ordering::Relaxed),
        start.elapsed()
    );
}

#[test]
fn obj_corners_with_texture_and_normal_indices_read_as_positions() {
    // A byte-order mark, `v/vt/vn` and `v//vn` corners, relative indices, a
    // quad, and a trailing group without faces (no element of its own).
    let mut text = String::from("\u{FEFF}# cube\nmtllib a.mtl\no cube\nusemtl stone\n");
    let cube = box_mesh(glam::DVec3::ZERO, glam::DVec3::ONE);
    for p in &cube.positions {
        text += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    text += "vt 0 0\nvn 0 0 1\n";
    for (k, t) in cube.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|i| i as i64 + 1);
        text += &match k % 3 {
            0 => format!("f {a}/1/1 {b}/1/1 {c}/1/1\n"),
            1 => format!("f {a}//1 {b}//1 {c}//1\n"),
            _ => format!("f {} {} {}\n", a - 9, b - 9, c - 9),
        };
    }
    text += "g trailing\n";
    let path = Path::new("textured.obj");
    let raw = read_raw_bytes(path, text.as_bytes(), Format::Obj, Unit::M).unwrap();
    assert_eq!(raw.len(), 1);
    assert_eq!((raw[0].name.as_str(), raw[0].mesh.triangles.len()), ("cube", 12));
    let model = model_from_raw(path, raw, &HygieneParams::default()).unwrap();
    assert!((model.elements[0].mesh().signed_volume() - 1.0).abs() < 1e-12);
}

#[test]
fn many_separate_shells_are_a_defect_not_a_quadratic_table() {
    // 20 000 separate tetrahedra (a 4 MB binary STL): nesting them used to
    // need a 20 000² table (3.2 GB).
    let start = Instant::now();
    let tetrahedra = |count: u32| {
        let mut mesh = Mesh::default();
        for i in 0..count {
            let o = glam::DVec3::new(f64::from(i % 200) * 2.0, f64::from(i / 200) * 2.0, 0.0);
            let base = mesh.positions.len() as u32;
            mesh.positions.extend([o, o + glam::DVec3::X, o + glam::DVec3::Y, o + glam::DVec3::Z]);
            mesh.triangles.extend([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]].map(|t| t.map(|k| base + k)));
        }
        mesh
    };
    let mesh = tetrahedra(20_000);
    let dir = scratch("readers_fuzz_shells");
    let path = dir.path("tetrahedra.stl");
    write_stl(&path, &mesh).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let raw = read_raw_bytes(&path, &bytes, Format::Stl, Unit::M).unwrap();
    let message = model_from_raw(&path, raw, &HygieneParams::default()).unwrap_err().to_string();
    assert!(message.contains("20000 separate closed surfaces, more than the 10000"), "{message}");
    // At the limit, nesting 10 000 shells takes seconds, not a 10 000² table.
    let raw = vec![swarmcast::foundation::mesh::io::RawElement::new("t", tetrahedra(10_000))];
    let model = model_from_raw(&path, raw, &HygieneParams::default()).unwrap();
    assert_eq!(model.elements[0].mesh().piece_count(), 10_000);
    assert!(start.elapsed() < Duration::from_secs(60), "{:?}", start.elapsed());
}

#[test]
fn an_element_far_from_the_origin_welds_in_linear_time() {
    // Coordinates of 1e14 m (a small element): weld keys used to saturate
    // to one cell and compare every vertex with every other.
    let offset = glam::DVec3::splat(1e14);
    let mesh = subdivided_box(offset, offset + glam::DVec3::new(64.0, 32.0, 16.0), 40);
    let vertices = mesh.positions.len();
    let stl = Mesh {
        positions: (0..mesh.triangles.len()).flat_map(|t| mesh.corners(t)).collect(),
        triangles: (0..mesh.triangles.len() as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
        scalars: Vec::new(),
    };
    let start = Instant::now();
    let model = model_from_raw(
        Path::new("far.stl"),
        vec![swarmcast::foundation::mesh::io::RawElement::new("far", stl)],
        &HygieneParams::default(),
    )
    .unwrap();
    assert!(model.elements[0].mesh().positions.len() <= vertices);
    assert!(start.elapsed() < Duration::from_secs(30), "{:?}", start.elapsed());
}

// ---------------------------------------------------------------------------
// Configuration.

const TOML_VALUES: [&str; 26] = [
    "nan",
    "-nan",
    "inf",
    "-inf",
    "1e309",
    "-1",
    "0",
    "18446744073709551615",
    "9223372036854775807",
    "-9223372036854775808",
    "\"auto\"",
    "\"\"",
    "\"z-\"",
    "[\"q+\"]",
    "[\"z- x\"]",
    "[]",
    "{}",
    "true",
    "\"\\u0000\"",
    "\"é→∞\"",
    "[1, \"a\"]",
    "{ x = 1 }",
    "0.5",
    "1979-05-27T07:32:00Z",
    "\"/nonexistent/classifier.json\"",
    "[[1]]",
];

fn check_config(text: &str) -> Result<(), String> {
    match Config::from_toml(text) {
        Err(e) if e.trim().is_empty() => Err("an empty error message".into()),
        Err(_) => Ok(()),
        Ok(config) => {
            let _ = config.validate();
            let written = config.to_toml_text().map_err(|e| format!("cannot write back: {e}"))?;
            Config::from_toml(&written).map(|_| ()).map_err(|e| format!("what it wrote does not read: {e}"))
        }
    }
}

fn check_override(text: &str) -> Result<(), String> {
    let o = match Override::parse(text) {
        Ok(o) => o,
        Err(e) => return if e.to_string().contains("the command line") { Ok(()) } else { Err(e.to_string()) },
    };
    match Config::load(None, &[o]) {
        Err(e) if e.to_string().trim().is_empty() => Err("an empty error message".into()),
        _ => Ok(()),
    }
}

fn mutate_text(rng: &mut ChaCha8Rng, text: &str, values: &[&str]) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for _ in 0..rng.random_range(1..=4) {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let i = rng.random_range(0..lines.len());
        match rng.random_range(0..8) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let copy = lines[i].clone();
                lines.insert(rng.random_range(0..=lines.len()), copy);
            }
            2 | 3 => {
                if let Some((key, _)) = lines[i].split_once('=') {
                    lines[i] = format!("{key}= {}", values.choose(rng).unwrap());
                }
            }
            4 => {
                let key = ["seed", "nonsense", "voxel", "cut.refine", "print.shell", "[agents]", "a.b.c"];
                lines.insert(i, format!("{} = {}", key.choose(rng).unwrap(), values.choose(rng).unwrap()));
            }
            5 => {
                let table = ["[voxel]", "[print.shell]", "[deflection.imported.x]", "[[cut]]", "[", "[seed]"];
                lines.insert(i, table.choose(rng).unwrap().to_string());
            }
            6 => {
                let mut bytes = std::mem::take(&mut lines[i]).into_bytes();
                mutate(rng, &mut bytes, text.as_bytes());
                lines[i] = String::from_utf8_lossy(&bytes).into_owned();
            }
            _ => {
                let cut = rng.random_range(0..=lines[i].len());
                let cut = (0..=cut).rev().find(|&c| lines[i].is_char_boundary(c)).unwrap_or(0);
                lines[i].truncate(cut);
                lines.truncate(i + 1);
            }
        }
    }
    lines.join("\n")
}

#[test]
fn the_config_loader_never_panics_on_mutated_files_or_options() {
    let start = Instant::now();
    let mut rng = rng(2);
    let base = Config::default().to_toml_text().unwrap();
    let total = cases(8000);
    let mut n = 0;
    let texts = std::iter::from_fn(|| {
        (n < total).then(|| {
            n += 1;
            match rng.random_range(0..10) {
                0 => (0..rng.random_range(1..500)).map(|_| rng.random_range(0x20u8..0x7F) as char).collect(),
                _ => mutate_text(&mut rng, &base, &TOML_VALUES),
            }
        })
    });
    let save = |t: &str| ("config.toml".to_string(), t.as_bytes().to_vec());
    let files = run_cases("config", texts.map(Arc::from), check_config, save);
    let keys = ["seed", "voxel.voxel_size", "voxel.max_voxels", "cut.refine", "modularize.modules", "print", "x.y"];
    let mut rng = self::rng(3);
    let mut n = 0;
    let options = std::iter::from_fn(|| {
        (n < total / 4).then(|| {
            n += 1;
            format!("{}={}", keys.choose(&mut rng).unwrap(), TOML_VALUES.choose(&mut rng).unwrap())
        })
    });
    let save = |t: &str| ("option.txt".to_string(), t.as_bytes().to_vec());
    let overrides = run_cases("option", options.map(Arc::from), check_override, save);
    // Values TOML cannot hold are errors from the command line, not panics.
    let e = Override::new("seed", u64::MAX).unwrap_err().to_string();
    assert!(e.starts_with("the command line: `seed` = 18446744073709551615: TOML cannot hold this value"), "{e}");
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        let path = PathBuf::from(std::ffi::OsString::from_vec(b"/tmp/\xFF.json".to_vec()));
        assert!(Override::new("classify.classifier", &path).is_err());
        let mut config = Config::default();
        config.classify.classifier = Some(path);
        let e = config.to_toml_text().unwrap_err().to_string();
        assert!(e.starts_with("the configuration: cannot be written as TOML"), "{e}");
    }
    eprintln!("readers_fuzz: {files} config files and {overrides} options, no panic ({:.1?})", start.elapsed());
}

// ---------------------------------------------------------------------------
// Classifier files.

const JSON_VALUES: [&str; 16] = [
    "null",
    "true",
    "\"standard\"",
    "0",
    "-1",
    "1e308",
    "-1e308",
    "5e-324",
    "18446744073709551615",
    "-9223372036854775808",
    "[]",
    "{}",
    "[1, 2, 3]",
    "[[0, 0, 0], [0, 0, 0], [0, 0, 0]]",
    "\"nan\"",
    "-0",
];

/// The shipped classifier with its samples cut to a few.
fn classifier_value() -> serde_json::Value {
    let text = std::fs::read_to_string(root().join("models/classifier.json")).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["samples"].as_array_mut().unwrap().truncate(6);
    value
}

/// A random node of `value` replaced, removed or repeated.
fn mutate_value(rng: &mut ChaCha8Rng, value: &mut serde_json::Value) {
    use serde_json::Value;
    // Walk down to a random node, as a JSON pointer.
    let mut pointer = String::new();
    let mut at = &*value;
    while rng.random_bool(0.75) {
        let (step, next) = match at {
            Value::Array(a) if !a.is_empty() => {
                let i = rng.random_range(0..a.len());
                (i.to_string(), &a[i])
            }
            Value::Object(o) if !o.is_empty() => {
                let (key, next) = o.iter().nth(rng.random_range(0..o.len())).unwrap();
                (key.replace('~', "~0").replace('/', "~1"), next)
            }
            _ => break,
        };
        pointer = format!("{pointer}/{step}");
        at = next;
    }
    let node = value.pointer_mut(&pointer).unwrap();
    match rng.random_range(0..4) {
        0 => match node {
            Value::Array(a) if !a.is_empty() => {
                let i = rng.random_range(0..a.len());
                if rng.random_bool(0.5) {
                    a.remove(i);
                } else {
                    let copy = a[i].clone();
                    a.push(copy);
                }
            }
            Value::Object(o) if !o.is_empty() => {
                let key = o.keys().nth(rng.random_range(0..o.len())).unwrap().clone();
                o.remove(&key);
            }
            _ => *node = Value::Null,
        },
        _ => *node = serde_json::from_str(JSON_VALUES.choose(rng).unwrap()).unwrap(),
    }
}

fn check_classifier(text: &str) -> Result<(), String> {
    let path = Path::new("fuzz/classifier.json");
    match ModelFile::from_json(path, text) {
        Err(e) => {
            let message = e.to_string();
            if message.starts_with("fuzz/classifier.json: ") && message.len() > "fuzz/classifier.json: ".len() {
                Ok(())
            } else {
                Err(format!("message does not name the file or says nothing: {message:?}"))
            }
        }
        Ok(file) => {
            // A file that loads classifies without panicking.
            let _ = file.model.predict_proba(&[0.5, 0.1, -2.0]);
            let _ = file.model.predict(&[f64::MAX, 0.0, f64::MIN_POSITIVE]);
            Ok(())
        }
    }
}

#[test]
fn the_classifier_loader_never_panics_on_mutated_files() {
    let start = Instant::now();
    let mut rng = rng(4);
    let base = classifier_value();
    let base_text = serde_json::to_string_pretty(&base).unwrap();
    let total = cases(8000);
    let mut n = 0;
    let texts = std::iter::from_fn(|| {
        (n < total).then(|| {
            n += 1;
            match rng.random_range(0..10) {
                0..=4 => {
                    let mut value = base.clone();
                    for _ in 0..rng.random_range(1..=3) {
                        mutate_value(&mut rng, &mut value);
                    }
                    value.to_string()
                }
                5..=8 => {
                    let mut bytes = base_text.clone().into_bytes();
                    for _ in 0..rng.random_range(1..=3) {
                        mutate(&mut rng, &mut bytes, b"");
                    }
                    String::from_utf8_lossy(&bytes).into_owned()
                }
                _ => {
                    // Deep nesting.
                    let depth = rng.random_range(1..100_000);
                    format!("{}{}", "[".repeat(depth), "]".repeat(rng.random_range(0..=depth)))
                }
            }
        })
    });
    let save = |t: &str| ("classifier.json".to_string(), t.as_bytes().to_vec());
    let ran = run_cases("classifier", texts.map(Arc::from), check_classifier, save);
    // JSON holds no NaN, but a model built in memory may: sample features too must be finite.
    let mut file = ModelFile::from_json(Path::new("c.json"), &base_text).unwrap();
    file.samples[2].features.normal_deviation = f64::NAN;
    let problem = file.validate().unwrap_err().to_string();
    assert_eq!(problem, "samples[2].features.normal_deviation: NaN, expected a finite number");
    eprintln!("readers_fuzz: {ran} classifier files, no panic ({:.1?})", start.elapsed());
}

// ---------------------------------------------------------------------------
// IFC models.

/// STEP-aware mutations of an IFC file: a reference to another, a missing
/// or the same entity; an entity's type replaced; a number made huge, zero,
/// negative or not a number; a record dropped or repeated; a list emptied.
fn mutate_step(rng: &mut ChaCha8Rng, text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let records: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].starts_with('#')).collect();
    let count = records.len().max(1);
    for _ in 0..rng.random_range(1..=3) {
        let Some(&i) = records.choose(rng) else { break };
        let own = lines[i].split('=').next().unwrap_or("#1").to_string();
        match rng.random_range(0..8) {
            0 | 1 => {
                // Point one reference elsewhere: another record, a missing one, itself.
                let refs: Vec<(usize, usize)> = lines[i]
                    .match_indices('#')
                    .skip(1)
                    .map(|(at, _)| {
                        let end = lines[i][at + 1..]
                            .find(|c: char| !c.is_ascii_digit())
                            .map_or(lines[i].len(), |e| at + 1 + e);
                        (at, end)
                    })
                    .collect();
                if let Some(&(at, end)) = refs.choose(rng) {
                    let target = match rng.random_range(0..3) {
                        0 => format!("#{}", rng.random_range(1..=count + 2)),
                        1 => format!("#{}", rng.random_range(100_000..u32::MAX as u64)),
                        _ => own.clone(),
                    };
                    lines[i].replace_range(at..end, &target);
                }
            }
            2 => {
                let types = [
                    "IFCPOLYLINE",
                    "IFCCARTESIANPOINT",
                    "IFCEXTRUDEDAREASOLID",
                    "IFCMAPPEDITEM",
                    "IFCWALL",
                    "IFCLOCALPLACEMENT",
                    "IFCTRIANGULATEDFACESET",
                    "IFCNOTATYPE",
                ];
                if let (Some(eq), Some(paren)) = (lines[i].find('='), lines[i].find('(')) {
                    if eq < paren {
                        lines[i].replace_range(eq + 1..paren, types.choose(rng).unwrap());
                    }
                }
            }
            3 | 4 => {
                let spans = number_spans(lines[i].as_bytes());
                if let Some(&(start, end)) = spans.choose(rng) {
                    let value =
                        ["1.E308", "0.", "-1.", "1.E-300", "-0.", "9999999999999999999", "1.#INF", "NAN", "1.E40"];
                    lines[i].replace_range(start..end, value.choose(rng).unwrap());
                }
            }
            5 => {
                lines.remove(i);
                break; // indices moved
            }
            6 => {
                let copy = lines[i].clone();
                lines.insert(i, copy);
                break;
            }
            _ => {
                if let (Some(open), Some(close)) = (lines[i].find("(("), lines[i].rfind("))")) {
                    if open < close {
                        lines[i].replace_range(open..close + 2, "()");
                    }
                }
            }
        }
    }
    let mut out = lines.join("\n");
    out.push('\n');
    out
}

/// Every error names the file; an element the reader cannot evaluate is
/// still named with a reason; what reads goes through hygiene.
fn check_ifc(case: &Case) -> Result<(), String> {
    let path = Path::new("fuzz").join(&case.name);
    let shown = path.display().to_string();
    match read_raw_bytes(&path, &case.bytes, Format::Ifc, Unit::M) {
        Err(e) => {
            let message = e.to_string();
            if !message.contains(&shown) {
                return Err(format!("message does not name the file: {message:?}"));
            }
            Ok(())
        }
        Ok(raw) => {
            for r in &raw {
                if r.bim.is_none() && r.unreadable.is_none() {
                    return Err(format!("element {} without its IFC identity", r.name));
                }
                if r.mesh.triangles.is_empty() && r.unreadable.as_deref().is_none_or(|u| u.trim().is_empty()) {
                    return Err(format!("element {} has no geometry and no reason", r.name));
                }
            }
            IFC_READ.fetch_add(1, Ordering::Relaxed);
            IFC_ELEMENTS.fetch_add(raw.iter().filter(|r| !r.mesh.triangles.is_empty()).count(), Ordering::Relaxed);
            let triangles: usize = raw.iter().map(|r| r.mesh.triangles.len()).sum();
            if triangles <= HYGIENE_TRIANGLES {
                match model_from_raw(&path, raw, &HygieneParams::default()) {
                    Err(e) if !e.to_string().contains(&shown) => return Err(format!("hygiene message: {e}")),
                    _ => {}
                }
            }
            Ok(())
        }
    }
}

#[test]
fn the_ifc_reader_never_panics_or_hangs_on_mutated_models() {
    let start = Instant::now();
    let mut rng = rng(4);
    let sample = std::fs::read_to_string(fixture("ifc/sample.ifc")).unwrap();
    let ifc2x3 = sample.replace("FILE_SCHEMA(('IFC4'))", "FILE_SCHEMA(('IFC2X3'))");
    let seeds = [sample, ifc2x3];
    let total = cases(1_500);
    let mut n = 0;
    let regressions = vec![
        Case { name: "empty.ifc".into(), bytes: Vec::new(), random: false },
        Case {
            name: "header_only.ifc".into(),
            bytes: b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\nENDSEC;\n".to_vec(),
            random: false,
        },
    ];
    let generated = std::iter::from_fn(move || {
        if n >= total {
            return None;
        }
        n += 1;
        let seed = seeds.choose(&mut rng).unwrap();
        let mut bytes = mutate_step(&mut rng, seed).into_bytes();
        if rng.random_bool(0.2) {
            let other = seed.as_bytes().to_vec();
            mutate(&mut rng, &mut bytes, &other);
        }
        Some(Case { name: format!("case_{n}.ifc"), bytes, random: false })
    });
    let save = |c: &Case| (c.name.clone(), c.bytes.clone());
    let ran = run_cases("ifc", regressions.into_iter().chain(generated).map(Arc::new), check_ifc, save);
    let (read, elements) = (IFC_READ.load(Ordering::Relaxed), IFC_ELEMENTS.load(Ordering::Relaxed));
    eprintln!(
        "readers_fuzz: {ran} IFC cases ({read} read, {elements} elements with geometry), no panic or hang ({:.1?})",
        start.elapsed()
    );
    // Mutations that reach the geometry, not only the parser's refusals.
    assert!(read * 2 > ran && elements > 5 * read, "{read} of {ran} cases read, {elements} elements");
}
