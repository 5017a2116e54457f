//! The layout holds what the README says of it (issue 11): the solver core imports none of the
//! layers around it (nor the viewer, file-watching or command-line crates), and every public
//! type of the library says what it is.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn sources(under: &str) -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    rust_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join(under), &mut files);
    files.sort();
    assert!(!files.is_empty(), "no sources under {under}");
    files.into_iter().map(|p| (p.clone(), std::fs::read_to_string(&p).unwrap())).collect()
}

#[test]
fn the_solver_imports_no_outer_layer() {
    let outer = ["crate::config", "crate::outputs", "crate::render", "crate::commands"];
    let crates = ["rerun", "notify", "clap", "indicatif", "toml"];
    for (path, text) in sources("src/solver") {
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for layer in outer {
                assert!(!code.contains(layer), "{}:{}: the solver uses {layer}", path.display(), n + 1);
            }
            for c in crates {
                let uses = code.trim_start().starts_with(&format!("use {c}")) || code.contains(&format!("{c}::"));
                assert!(!uses, "{}:{}: the solver uses the {c} crate", path.display(), n + 1);
            }
        }
    }
}

#[test]
fn every_public_type_has_a_doc_comment() {
    let mut missing = Vec::new();
    for (path, text) in sources("src") {
        let lines: Vec<&str> = text.lines().collect();
        for (n, line) in lines.iter().enumerate() {
            let t = line.trim_start();
            if !["pub struct ", "pub enum ", "pub trait ", "pub type "].iter().any(|k| t.starts_with(k)) {
                continue;
            }
            // Above the item: its attributes, then its doc comment.
            let doc = lines[..n]
                .iter()
                .rev()
                .map(|l| l.trim_start())
                .find(|l| !l.starts_with("#["))
                .is_some_and(|l| l.starts_with("///"));
            if !doc {
                missing.push(format!("{}:{}: {}", path.display(), n + 1, t));
            }
        }
    }
    assert!(missing.is_empty(), "public types without a doc comment:\n{}", missing.join("\n"));
}
