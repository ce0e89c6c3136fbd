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
        // The README's first code block: the main job, then the test command.
        let block = readme.split("```sh\n").nth(1).and_then(|b| b.split("```").next()).unwrap();
        let commands: Vec<&str> = block
            .lines()
            .filter_map(|l| l.split('#').next().map(str::trim))
            .filter(|l| !l.is_empty())
            .collect();
        assert_eq!(commands, ["cargo xtask reproduce-table2", "cargo xtask test"]);
        assert!(ci.lines().any(|l| l.trim() == commands[1]), ".ci/run must run `{}`", commands[1]);
        // And that command runs the workspace's tests and the Python suites.
        let main = fs::read_to_string(root.join("xtask/src/main.rs")).unwrap();
        assert!(main.contains(r#"["test", "--workspace", "--locked"]"#));
        assert!(main.contains("python::pytest(&root)"));
    }

    /// Every number literal of a JSON text, in document order (outside strings).
    fn json_number_literals(text: &str) -> Vec<&str> {
        let bytes = text.as_bytes();
        let (mut out, mut i, mut in_string) = (Vec::new(), 0, false);
        while i < bytes.len() {
            let b = bytes[i];
            if in_string {
                match b {
                    b'\\' => i += 1,
                    b'"' => in_string = false,
                    _ => {}
                }
                i += 1;
            } else if b == b'"' {
                in_string = true;
                i += 1;
            } else if b == b'-' || b.is_ascii_digit() {
                let start = i;
                while i < bytes.len()
                    && matches!(bytes[i], b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E')
                {
                    i += 1;
                }
                out.push(&text[start..i]);
            } else {
                i += 1;
            }
        }
        out
    }

    fn json_numbers(v: &serde_json::Value, out: &mut Vec<f64>) {
        match v {
            serde_json::Value::Number(n) => out.push(n.as_f64().expect("finite")),
            serde_json::Value::Array(a) => a.iter().for_each(|x| json_numbers(x, out)),
            serde_json::Value::Object(o) => o.values().for_each(|x| json_numbers(x, out)),
            _ => {}
        }
    }

    /// The oracle tests compare bits, so the JSON reader must turn each decimal into the
    /// nearest double, as Rust's own `str::parse` does. serde_json does that only with its
    /// `float_roundtrip` feature (without it 31 numbers of `ode_oracle.json` and 103 of
    /// `puma_fk_oracle.json` read one ulp off); this check fails if the feature is dropped.
    #[test]
    fn oracle_numbers_parse_to_the_nearest_double() {
        let dir = workspace_root().join("fixtures");
        let mut checked = 0;
        for e in fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path();
            if p.extension().is_none_or(|x| x != "json") {
                continue;
            }
            let text = fs::read_to_string(&p).unwrap();
            // serde_json's map keeps document order only with `preserve_order`; compare as
            // multisets of bit patterns instead.
            let value: serde_json::Value = serde_json::from_str(&text).unwrap();
            let mut parsed = Vec::new();
            json_numbers(&value, &mut parsed);
            let mut exact: Vec<u64> = json_number_literals(&text)
                .iter()
                .map(|s| s.parse::<f64>().unwrap().to_bits())
                .collect();
            let mut got: Vec<u64> = parsed.iter().map(|x| x.to_bits()).collect();
            exact.sort_unstable();
            got.sort_unstable();
            assert_eq!(got.len(), exact.len(), "{}: number count", p.display());
            let off = got.iter().zip(&exact).filter(|(a, b)| a != b).count();
            assert_eq!(off, 0, "{}: {off} numbers parse to another double", p.display());
            checked += got.len();
        }
        assert!(checked > 2000, "only {checked} numbers checked");
    }

    /// The protocol's specification shows the example plant the tests run, as it is.
    #[test]
    fn the_plant_protocol_doc_shows_the_tested_example() {
        let root = workspace_root();
        let doc = fs::read_to_string(root.join("docs/plant-protocol.md")).unwrap();
        let code = fs::read_to_string(root.join("examples/plant-protocol/toy_plant.py")).unwrap();
        assert!(doc.contains(&code), "docs/plant-protocol.md does not show toy_plant.py verbatim");
    }
}
