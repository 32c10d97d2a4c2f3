//! The layering of `src/`, checked from its source text.
//!
//! `src/` has four layers, ranked by the first path component: `foundation`
//! (0), `stages` (1), `app` (2) and the binary, `cli` (3; `src/main.rs` counts
//! as `cli`). A *module* is the second level: `foundation::mesh` (a folder) or
//! `foundation::error` (a file) or `cli::run`. The checker reads every path
//! that starts with `crate::`, `super::` or `self::` (and `swarmcast::` in the
//! binary), in `use` lines, grouped `use a::{b::c, d}` trees and inline paths
//! alike, ignoring comments (doc comments too) and string and char literals, and
//! skipping `#[cfg(test)]` items (`mod tests { … }`, `use …;`): test code may
//! use anything. The rules:
//!
//! 1. no module imports from a module of a higher layer ("up a layer");
//! 2. the graph of imports between modules is acyclic;
//! 3. within each module folder, the graph among its sibling files and
//!    subfolders (not `mod.rs`) is acyclic; an edge is a path such as
//!    `super::refine::x` or `crate::stages::cut::refine::x` that names a sibling.
//!
//! Re-exports in `lib.rs` are fine: `crate::Error` resolves to where `lib.rs`
//! takes it from (`foundation::error`). Names that `mod.rs` re-exports are
//! only seen as imports from the folder's module itself.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

const LAYERS: [&str; 4] = ["foundation", "stages", "app", "cli"];

/// An import graph: node → (node it imports → first such import, for the message).
type Graph = BTreeMap<String, BTreeMap<String, String>>;

struct Token {
    text: String,
    line: usize,
}

/// The layering violations of the source tree at `src`, one message each.
pub fn check_layers(src: &Path) -> Vec<String> {
    let mut files = Vec::new();
    rs_files(src, &mut files);
    let module_path = |file: &Path| -> Vec<String> {
        let rel = file.strip_prefix(src).unwrap().with_extension("");
        let p: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into_owned()).filter(|c| c != "mod").collect();
        match p.as_slice() {
            [root] if root == "lib" => vec![],
            [root] if root == "main" => vec!["cli".to_string()],
            _ => p,
        }
    };
    // Every module path of a file or folder, to tell modules from items.
    let known: BTreeSet<Vec<String>> =
        files.iter().flat_map(|f| (1..=module_path(f).len()).map(move |n| module_path(f)[..n].to_vec())).collect();
    // What `lib.rs` re-exports (`Error` → `foundation::error::Error`).
    let toks = tokens(&fs::read_to_string(src.join("lib.rs")).unwrap_or_default());
    let mut reexports = Vec::new();
    for i in (0..toks.len()).filter(|&i| toks[i].text == "use") {
        use_tree(&toks, i + 1, Vec::new(), &mut reexports);
    }
    let aliases: BTreeMap<String, Vec<String>> =
        reexports.into_iter().map(|(_, path)| (path.last().unwrap().clone(), path)).collect();

    let (mut violations, mut modules, mut siblings) = (Vec::new(), Graph::new(), Graph::new());
    for file in &files {
        let here = module_path(file);
        let shown = format!("src/{}", file.strip_prefix(src).unwrap().display());
        if here.is_empty() {
            continue; // lib.rs: its re-exports are fine
        }
        let Some(from_rank) = rank(&here[0]) else {
            violations.push(format!("{shown}: `{}` is in no layer ({})", here[0], LAYERS.join(", ")));
            continue;
        };
        let binary = here[0] == "cli";
        let roots: &[&str] =
            if binary { &["crate", "super", "self", "swarmcast"] } else { &["crate", "super", "self"] };
        for (line, path) in paths(&tokens(&fs::read_to_string(file).unwrap()), roots) {
            let import = path.join("::");
            let mut target: Vec<String> = match path[0].as_str() {
                "super" | "self" => {
                    let ups = path.iter().take_while(|s| *s == "super").count();
                    let base = &here[..here.len().saturating_sub(ups)];
                    base.iter().chain(path.iter().skip(ups.max(1))).cloned().collect()
                }
                _ => path[1..].to_vec(), // `crate::`, `swarmcast::`: the binary's root holds only `cli`
            };
            let library = path[0] == "swarmcast" || (path[0] == "crate" && !binary);
            if library && !target.is_empty() && !LAYERS.contains(&target[0].as_str()) {
                if let Some(real) = aliases.get(&target[0]) {
                    target.splice(..1, real.iter().cloned());
                }
            }
            let Some(to_rank) = target.first().and_then(|top| rank(top)) else { continue };
            let key =
                |p: &[String]| if p.len() >= 2 && known.contains(&p[..2]) { p[..2].join("::") } else { p[0].clone() };
            let (from, to) = (key(&here), key(&target));
            let seen = format!("{shown}:{line} `{import}`");
            if to_rank > from_rank {
                violations
                    .push(format!("{seen} goes up a layer: {from} (layer {from_rank}) imports {to} (layer {to_rank})"));
            }
            if from != to {
                modules.entry(from).or_default().entry(to).or_insert_with(|| seen.clone());
            }
            // Rule 3: the first component where the two paths part, if both name files or folders.
            if let Some(d) = (2..here.len().min(target.len())).find(|&d| here[d] != target[d]) {
                if here[..d] == target[..d] && known.contains(&target[..=d]) {
                    let node = |p: &[String]| p[..=d].join("::");
                    siblings.entry(node(&here)).or_default().entry(node(&target)).or_insert(seen);
                }
            }
        }
    }
    for (graph, what) in [(&modules, "modules"), (&siblings, "sibling files")] {
        for scc in cycles(graph) {
            let edges: Vec<String> = scc
                .iter()
                .flat_map(|a| {
                    graph[*a].iter().filter(|(b, _)| scc.contains(&b.as_str())).map(move |(b, seen)| (a, b, seen))
                })
                .map(|(a, b, seen)| format!("\n    {a} → {b}: {seen}"))
                .collect();
            violations.push(format!("cycle among {what} {}:{}", scc.join(", "), edges.concat()));
        }
    }
    violations
}

fn rank(top: &str) -> Option<usize> {
    LAYERS.iter().position(|l| *l == top)
}

/// The `.rs` files under `dir`, sorted.
fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rs_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The identifiers, `::` and other punctuation of Rust source `text`, with their lines; comments
/// (doc comments too) and string and char literals are left out.
fn tokens(text: &str) -> Vec<Token> {
    let c: Vec<char> = text.chars().collect();
    let at = |i: usize, s: &str| s.chars().enumerate().all(|(k, ch)| c.get(i + k) == Some(&ch));
    let ident = |i: usize| c.get(i).is_some_and(|ch| ch.is_alphanumeric() || *ch == '_');
    let (mut out, mut i, mut line) = (Vec::new(), 0, 1);
    while i < c.len() {
        let start = i;
        if ident(i) {
            while ident(i) {
                i += 1;
            }
            let word: String = c[start..i].iter().collect();
            let hashes = c[i..].iter().take_while(|ch| **ch == '#').count();
            if (word == "r" || word == "br") && c.get(i + hashes) == Some(&'"') {
                let end = format!("\"{}", "#".repeat(hashes));
                i = (i + hashes + 1..c.len()).find(|&k| at(k, &end)).map_or(c.len(), |k| k + end.len());
            } else {
                out.push(Token { text: word, line });
            }
        } else if at(i, "//") {
            i = (i..c.len()).find(|&k| c[k] == '\n').unwrap_or(c.len());
        } else if at(i, "/*") {
            let mut depth = 0; // block comments nest
            while i < c.len() {
                let step = i32::from(at(i, "/*")) - i32::from(at(i, "*/"));
                depth += step;
                i += if step == 0 { 1 } else { 2 };
                if depth == 0 {
                    break;
                }
            }
        } else if c[i] == '"' || (c[i] == '\'' && (at(i + 1, "\\") || at(i + 2, "'"))) {
            i += 1; // a string or char literal (not a lifetime), to its unescaped closing quote
            while i < c.len() && c[i] != c[start] {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
        } else {
            i += if at(i, "::") { 2 } else { 1 };
            if !c[start].is_whitespace() {
                out.push(Token { text: c[start..i].iter().collect(), line });
            }
        }
        line += c[start..i.min(c.len())].iter().filter(|&&ch| ch == '\n').count();
    }
    out
}

/// The paths in `toks` that start with one of `roots`, each with its use tree expanded and its
/// line, leaving out the items under `#[cfg(test)]` (`mod name { … }`, `use …;`).
fn paths(toks: &[Token], roots: &[&str]) -> Vec<(usize, Vec<String>)> {
    const TEST: [&str; 7] = ["#", "[", "cfg", "(", "test", ")", "]"];
    let text = |i: usize| toks.get(i).map_or("", |t| t.text.as_str());
    let (mut out, mut i) = (Vec::new(), 0);
    while i < toks.len() {
        if (0..TEST.len()).all(|k| text(i + k) == TEST[k]) {
            let j = i + TEST.len() + usize::from(text(i + TEST.len()) == "pub");
            let mut depth = 0;
            let end = match (text(j), text(j + 2)) {
                ("mod", "{") => (j + 2..toks.len()).find(|&k| {
                    depth += i32::from(text(k) == "{") - i32::from(text(k) == "}");
                    depth == 0
                }),
                ("use", _) => (j..toks.len()).find(|&k| text(k) == ";"),
                _ => None,
            };
            if let Some(end) = end {
                i = end + 1;
                continue;
            }
        }
        let continued = i > 0 && matches!(text(i - 1), "::" | "$");
        if roots.contains(&text(i)) && text(i + 1) == "::" && !continued {
            use_tree(toks, i, Vec::new(), &mut out);
        }
        i += 1;
    }
    out
}

/// Reads the use tree (or plain path) at `toks[i]` below `path`, adding each full path it names
/// to `out`; returns the index after it.
fn use_tree(toks: &[Token], mut i: usize, mut path: Vec<String>, out: &mut Vec<(usize, Vec<String>)>) -> usize {
    let text = |i: usize| toks.get(i).map_or("", |t| t.text.as_str());
    let line = toks.get(i).map_or(0, |t| t.line);
    while let Some(t) = toks.get(i) {
        if t.text == "{" {
            i += 1;
            while !matches!(text(i), "}" | "") {
                i = use_tree(toks, i, path.clone(), out).max(i + 1);
                i += usize::from(text(i) == ",");
            }
            return i + 1;
        }
        let ident = t.text.chars().all(|ch| ch.is_alphanumeric() || ch == '_');
        if !ident && t.text != "*" {
            break;
        }
        if ident && (t.text != "self" || path.is_empty()) {
            path.push(t.text.clone()); // but `fem::{self, …}` names `fem`
        }
        i += 1;
        if text(i) != "::" {
            break;
        }
        i += 1;
    }
    if text(i) == "as" {
        i += 2;
    }
    if !path.is_empty() {
        out.push((line, path));
    }
    i
}

fn reachable<'a>(graph: &'a Graph, from: &'a str) -> BTreeSet<&'a str> {
    let (mut seen, mut todo) = (BTreeSet::new(), vec![from]);
    while let Some(v) = todo.pop() {
        for w in graph.get(v).into_iter().flat_map(|e| e.keys()) {
            if seen.insert(w.as_str()) {
                todo.push(w);
            }
        }
    }
    seen
}

/// The strongly connected components of `graph` with more than one node, each sorted.
fn cycles(graph: &Graph) -> Vec<Vec<&str>> {
    let reach: BTreeMap<&str, BTreeSet<&str>> = graph.keys().map(|v| (v.as_str(), reachable(graph, v))).collect();
    let on_cycle = reach.iter().filter(|(v, r)| r.contains(*v));
    let sccs: BTreeSet<Vec<&str>> = on_cycle
        .map(|(v, r)| r.iter().copied().filter(|w| reach.get(w).is_some_and(|rw| rw.contains(v))).collect())
        .collect();
    sccs.into_iter().collect()
}

#[test]
fn src_tree_is_layered() {
    let violations = check_layers(&crate::common::root().join("src"));
    assert!(violations.is_empty(), "{} layering violation(s):\n{}", violations.len(), violations.join("\n"));
}

/// A clean synthetic tree with `changes` written over it.
fn synthetic(changes: &[(&str, &str)]) -> tempfile::TempDir {
    let clean = [
        ("lib.rs", "pub mod app; pub mod foundation; pub mod stages;\npub use foundation::error::{Error, Result};"),
        ("foundation/mod.rs", "pub mod error; pub mod mesh;"),
        ("foundation/error.rs", "pub struct Error;\npub type Result<T> = std::result::Result<T, Error>;"),
        ("foundation/mesh/mod.rs", "mod io; mod weld;\npub struct Mesh;\npub use io::read;"),
        ("foundation/mesh/io.rs", "use super::{weld::weld, Mesh};\npub fn read() -> crate::Result<Mesh> { todo!() }"),
        ("foundation/mesh/weld.rs", "pub fn weld() -> super::Mesh { super::Mesh }"),
        ("stages/mod.rs", "pub mod cut; pub mod voxel;"),
        ("stages/voxel.rs", "use crate::foundation::{error::Result, mesh::{self, Mesh}};\npub fn voxelize() {}"),
        ("stages/cut/mod.rs", "mod labels; mod refine;\nuse crate::stages::voxel::voxelize;\npub struct X;"),
        ("stages/cut/labels.rs", "pub const NONE: u32 = 0;"),
        ("stages/cut/refine.rs", "use super::labels::NONE;\nfn f() { crate::stages::voxel::voxelize(); }"),
        ("app/mod.rs", "use crate::stages::{cut::X, voxel};\nuse crate::foundation::mesh::Mesh;"),
        ("main.rs", "mod cli;\nfn main() { cli::main() }"),
        ("cli/mod.rs", "mod run;\npub fn main() { run::run() }"),
        ("cli/run.rs", "use swarmcast::{app, stages::cut::X};\npub fn run() { let _ = swarmcast::Error; }"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (path, text) in clean.iter().chain(changes) {
        let path = dir.path().join(path);
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(path, text).unwrap();
    }
    dir
}

fn violations(changes: &[(&str, &str)]) -> Vec<String> {
    check_layers(synthetic(changes).path())
}

#[test]
fn a_clean_tree_passes() {
    assert_eq!(violations(&[]), Vec::<String>::new());
}

#[test]
fn an_upward_import_fails() {
    // (Importing back down as well, the two modules also form a cycle.)
    let v = violations(&[("foundation/predicates.rs", "use std::fmt;\nuse crate::stages::cut::X;")]);
    assert_eq!(v.len(), 1, "{v:#?}");
    assert!(v[0].starts_with("src/foundation/predicates.rs:2 `crate::stages::cut::X` goes up a layer"), "{v:#?}");
    let v = violations(&[("stages/cut/refine.rs", "fn f() -> crate::app::Run { todo!() }")]);
    assert!(v[0].ends_with("up a layer: stages::cut (layer 1) imports app (layer 2)"), "{v:#?}");
    assert!(v[1].starts_with("cycle among modules app, stages::cut:"), "{v:#?}");
}

#[test]
fn a_cycle_between_modules_fails() {
    let v = violations(&[("stages/voxel.rs", "pub fn voxelize() { let _ = crate::stages::cut::X; }")]);
    assert_eq!(v.len(), 1, "{v:#?}");
    assert!(v[0].starts_with("cycle among modules stages::cut, stages::voxel:"), "{}", v[0]);
}

#[test]
fn a_cycle_between_sibling_files_fails() {
    let labels = "use super::{refine::grow, NONE as _};\npub const NONE: u32 = 0;";
    let v = violations(&[("stages/cut/labels.rs", labels)]);
    assert_eq!(v.len(), 1, "{v:#?}");
    assert!(v[0].starts_with("cycle among sibling files stages::cut::labels, stages::cut::refine:"), "{}", v[0]);
    let v = violations(&[("foundation/mesh/weld.rs", "pub fn weld() { crate::foundation::mesh::io::read(); }")]);
    assert!(v.len() == 1 && v[0].contains("foundation::mesh::io, foundation::mesh::weld"), "{v:#?}");
}

#[test]
fn test_code_comments_and_strings_may_import_anything() {
    let error = r##"//! Not `use crate::stages::cut::X;`: a doc comment.
/* crate::app::y /* nested */ crate::app::z */
/// crate::stages::cut::X
pub struct Error<'a>(&'a str);
const S: &str = "crate::stages::cut::X \" crate::app::x";
const R: &str = r#"crate::app::"quoted"::x"#;
const C: [char; 2] = ['"', '\''];
#[cfg(test)]
mod tests {
    use crate::stages::cut::X;
    fn f() { let _ = '}'; crate::app::run(); }
}
#[cfg(test)]
use crate::app::helper;
"##;
    assert_eq!(violations(&[("foundation/error.rs", error)]), Vec::<String>::new());
    // The code after the test items is still read, on the right line.
    let v = violations(&[("foundation/error.rs", &format!("{error}use crate::stages::voxel;\n"))]);
    assert!(v[0].starts_with("src/foundation/error.rs:15 `crate::stages::voxel` goes up a layer"), "{v:#?}");
}
