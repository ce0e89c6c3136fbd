//! Repository checks that run as ordinary tests (`cargo test --workspace`): documentation
//! coverage of the crates, `//!` headers on every Rust file, no fused multiply-add in numeric
//! code.

use std::path::{Path, PathBuf};

/// The workspace root (the parent of this crate's directory).
pub(crate) fn workspace_root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.parent().map(Path::to_path_buf).unwrap_or_else(|| here.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::workspace_root;
    use std::fs;
    use std::path::{Path, PathBuf};

    fn crate_names() -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(workspace_root().join("crates"))
            .expect("crates/ exists")
            .filter_map(|e| e.ok())
            .filter(|e| e.path().join("Cargo.toml").is_file())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = fs::read_dir(dir) else { return };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n == "target") {
                    continue;
                }
                rust_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }

    #[test]
    fn every_crate_has_an_architecture_section() {
        let arch = fs::read_to_string(workspace_root().join("docs/ARCHITECTURE.md"))
            .expect("docs/ARCHITECTURE.md exists");
        let names = crate_names();
        assert!(names.len() >= 6, "expected the six crates, found {names:?}");
        let missing: Vec<_> = names
            .iter()
            .filter(|n| {
                !arch.lines().any(|l| l.starts_with("### ") && l.contains(&format!("crates/{n}")))
            })
            .collect();
        assert!(missing.is_empty(), "crates without a `### crates/<name>` section: {missing:?}");
    }

    #[test]
    fn architecture_states_the_invariants() {
        let arch = fs::read_to_string(workspace_root().join("docs/ARCHITECTURE.md")).unwrap();
        for needle in ["knows no robots", "knows no physics", "file system", "one seed"] {
            assert!(arch.contains(needle), "ARCHITECTURE.md lacks the invariant `{needle}`");
        }
    }

    #[test]
    fn every_rust_file_starts_with_module_docs() {
        let root = workspace_root();
        let mut files = Vec::new();
        rust_files(&root.join("crates"), &mut files);
        rust_files(&root.join("xtask"), &mut files);
        let bad: Vec<_> = files
            .iter()
            .filter(|p| {
                let text = fs::read_to_string(p).unwrap_or_default();
                !text.trim_start().starts_with("//!")
            })
            .collect();
        assert!(bad.is_empty(), "files without a leading //! doc comment: {bad:?}");
    }

    #[test]
    fn no_fused_multiply_add_in_numeric_code() {
        let root = workspace_root();
        let mut files = Vec::new();
        rust_files(&root.join("crates"), &mut files);
        let needle = ["mul", "_add("].concat();
        let bad: Vec<_> = files
            .iter()
            .filter(|p| fs::read_to_string(p).unwrap_or_default().contains(&needle))
            .collect();
        assert!(bad.is_empty(), "fused multiply-add found in: {bad:?}");
    }

    #[test]
    fn readme_test_command_is_what_ci_runs() {
        let root = workspace_root();
        let readme = fs::read_to_string(root.join("README.md")).unwrap();
        let ci = fs::read_to_string(root.join(".ci/run")).unwrap();
        assert!(readme.contains("cargo xtask reproduce-table2"));
        assert!(readme.contains("cargo test --workspace"));
        assert!(ci.contains("cargo test --workspace"));
    }
}
