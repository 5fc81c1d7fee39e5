//! The layers of docs/architecture.md ("Layers and where they live"), kept
//! by a test: every `crate::X` a module of `src/` names (outside comments)
//! must be a layer below its own. `STILL_UP` lists arrows up that are
//! still to be removed, with the file that draws them; it is empty now
//! (issue 24 removed the last, a `Solution` built from the `Problem`) and
//! may only shrink: a new arrow up fails, and so does a listed one that is
//! gone (take it off the list).

mod common;

use std::collections::BTreeSet;
use std::path::Path;

/// The top-level modules of `src/`, lowest first: each may import only
/// those before it.
const LAYERS: &[&str] = &[
    "choice",
    "json",
    "console",
    "model",
    "ocp",
    "output",
    "transcription",
    "simulate",
    "interop",
    "backend",
    "solution",
    "problem",
    "import",
    "run",
    "report",
    "plot",
    "sweep",
    "cli",
    "commands",
    "lib",
    "main",
];

/// Macros exported at the crate root by a module: the module they belong to.
const MACROS: &[(&str, &str)] = &[("errln", "console"), ("outln", "console")];

/// Arrows up that remain: (file under src/, the layer it names). None do.
const STILL_UP: &[(&str, &str)] = &[];

fn layer_of(file: &str) -> &str {
    let top = file.split('/').next().unwrap();
    top.strip_suffix(".rs").unwrap_or(top)
}

fn rank(layer: &str) -> usize {
    LAYERS
        .iter()
        .position(|l| *l == layer)
        .unwrap_or_else(|| panic!("module `{layer}` is not in LAYERS: place it in the order"))
}

fn sources(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            sources(&p, root, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            let rel = p
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            out.push((rel, std::fs::read_to_string(&p).unwrap()));
        }
    }
}

/// (file, layer named) for every `crate::NAME` outside comments.
fn arrows() -> BTreeSet<(String, String)> {
    let root = common::path("src");
    let mut files = Vec::new();
    sources(&root, &root, &mut files);
    let mut out = BTreeSet::new();
    for (file, text) in &files {
        for line in text.lines() {
            let code = line.split("//").next().unwrap();
            let mut rest = code;
            while let Some(i) = rest.find("crate::") {
                let after = &rest[i + "crate::".len()..];
                let name: String = after
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                let target = MACROS
                    .iter()
                    .find(|(m, _)| *m == name)
                    .map_or(name.as_str(), |(_, module)| module)
                    .to_string();
                if !target.is_empty() && target != layer_of(file) {
                    out.insert((file.clone(), target));
                }
                rest = after;
            }
        }
    }
    out
}

#[test]
fn every_import_runs_down_the_layers() {
    let arrows = arrows();
    assert!(arrows.len() > 50, "too few imports found: {arrows:?}");
    let up: BTreeSet<(String, String)> = arrows
        .iter()
        .filter(|(file, target)| rank(target) > rank(layer_of(file)))
        .cloned()
        .collect();
    let listed: BTreeSet<(String, String)> = STILL_UP
        .iter()
        .map(|(f, t)| (f.to_string(), t.to_string()))
        .collect();
    let new: Vec<_> = up.difference(&listed).collect();
    assert!(
        new.is_empty(),
        "imports up the layers (docs/architecture.md): {new:?}; move what both layers need below them"
    );
    let gone: Vec<_> = listed.difference(&up).collect();
    assert!(
        gone.is_empty(),
        "arrows up listed in STILL_UP that the code no longer has: {gone:?}; remove them from the list"
    );
}

#[test]
fn an_import_up_the_layers_is_found() {
    // The check above sees an arrow up wherever one is drawn: the layer the
    // solution builder once imported is above it, and a `crate::` path to
    // it outside a comment would be found and ranked so.
    assert!(rank("problem") > rank(layer_of("solution/build.rs")));
    let arrows = arrows();
    assert!(
        arrows.contains(&("run.rs".to_string(), "solution".to_string())),
        "the scan misses crate::solution in run.rs: {arrows:?}"
    );
    assert!(
        !arrows
            .iter()
            .any(|(file, target)| file.starts_with("solution/") && target == "problem"),
        "the solution layer imports the problem file's layer again"
    );
}

#[test]
fn the_model_and_the_continuous_problem_import_nothing_above_them() {
    // The bottom of the house, which every back-end stands on: the model
    // knows no grid or solver, the continuous problem no problem file.
    for (file, target) in arrows() {
        let layer = layer_of(&file);
        if layer == "model" {
            assert_eq!(target, "choice", "{file} imports crate::{target}");
        }
        if layer == "ocp" {
            assert_eq!(target, "model", "{file} imports crate::{target}");
        }
    }
}
