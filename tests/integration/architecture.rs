//! The dependency rule of `src/lib.rs`, checked: every `crate::` path in a
//! module's code (comments left out, tests included) names itself or a
//! module the rule allows.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The rule table of `src/lib.rs`: module → modules it may use.
fn rule(lib: &str) -> BTreeMap<String, BTreeSet<String>> {
    lib.lines()
        .filter_map(|line| line.strip_prefix("//! | `"))
        .filter_map(|row| {
            let (module, rest) = row.split_once("` |")?;
            let allowed = rest.trim_end_matches('|').split(',').map(str::trim);
            Some((
                module.to_string(),
                allowed
                    .filter(|m| !m.is_empty())
                    .map(String::from)
                    .collect(),
            ))
        })
        .collect()
}

fn rust_files(path: &Path, into: &mut Vec<PathBuf>) {
    if path.is_dir() {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(path)
            .expect("read dir")
            .map(|e| e.expect("entry").path())
            .collect();
        entries.sort();
        for entry in entries {
            rust_files(&entry, into);
        }
    } else if path.is_file() && path.extension().is_some_and(|e| e == "rs") {
        into.push(path.to_path_buf());
    }
}

/// The top-level modules a file's code names through `crate::`, with the
/// line of each first use (line comments and doc comments left out).
fn uses(text: &str) -> BTreeMap<String, usize> {
    let mut found = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(at) = rest.find("crate::") {
            let after = &rest[at + "crate::".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            // `crate::{a, b}` names each of a and b.
            if name.is_empty() && after.starts_with('{') {
                let group = after[1..].split('}').next().unwrap_or("");
                for item in group.split(',') {
                    let module = item.trim().split("::").next().unwrap_or("").trim();
                    if !module.is_empty() {
                        found.entry(module.to_string()).or_insert(n + 1);
                    }
                }
            } else if !name.is_empty() {
                found.entry(name).or_insert(n + 1);
            }
            rest = after;
        }
    }
    found
}

#[test]
fn every_module_uses_only_what_the_rule_in_lib_rs_allows() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(root.join("lib.rs")).expect("lib.rs");
    let rule = rule(&lib);
    let declared: BTreeSet<String> = lib
        .lines()
        .filter_map(|l| {
            l.strip_prefix("pub mod ")
                .or_else(|| l.strip_prefix("mod "))
        })
        .map(|l| l.trim_end_matches(';').to_string())
        .collect();
    assert_eq!(
        rule.keys().cloned().collect::<BTreeSet<_>>(),
        declared,
        "the rule table must list every module of lib.rs"
    );
    let mut broken = Vec::new();
    for (module, allowed) in &rule {
        let mut files = Vec::new();
        rust_files(&root.join(module), &mut files);
        rust_files(&root.join(format!("{module}.rs")), &mut files);
        assert!(!files.is_empty(), "no source for module {module}");
        for file in files {
            let text = std::fs::read_to_string(&file).expect("source");
            for (used, line) in uses(&text) {
                if used != *module && !allowed.contains(&used) {
                    broken.push(format!(
                        "{}:{line}: {module} → {used}",
                        file.strip_prefix(&root).unwrap_or(&file).display()
                    ));
                }
            }
        }
    }
    assert!(
        broken.is_empty(),
        "dependencies the rule does not allow:\n{}",
        broken.join("\n")
    );
}

#[test]
fn the_checker_sees_paths_groups_and_ignores_comments() {
    let text = "use crate::jobs::Store;\n// crate::api is only mentioned\nlet x = crate::{geo::A, terrain};\n/// [`crate::config`]\n";
    let found: Vec<String> = uses(text).into_keys().collect();
    assert_eq!(found, ["geo", "jobs", "terrain"]);
    let rule = rule("//! | `a` | b, c |\n//! | `d` | |\n");
    assert_eq!(rule["a"].iter().collect::<Vec<_>>(), ["b", "c"]);
    assert!(rule["d"].is_empty());
}
