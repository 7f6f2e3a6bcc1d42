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

/// `text` with comments and the contents of string and char literals
/// blanked out, so that only code is searched.
fn code_only(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < chars.len() {
                if chars[i] == '/' && chars.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c == '"' || (c == 'r' && matches!(next, Some('"') | Some('#'))) {
            // A string, raw (r"…", r#"…"#) or not.
            let raw = c == 'r';
            let mut hashes = 0;
            if raw {
                i += 1;
                while chars.get(i) == Some(&'#') {
                    hashes += 1;
                    i += 1;
                }
                if chars.get(i) != Some(&'"') {
                    out.push('r');
                    continue;
                }
            }
            i += 1;
            while i < chars.len() {
                if !raw && chars[i] == '\\' {
                    i += 2;
                    continue;
                }
                if chars[i] == '"' && (0..hashes).all(|h| chars.get(i + 1 + h) == Some(&'#')) {
                    i += 1 + hashes;
                    break;
                }
                i += 1;
            }
            out.push_str("\"\"");
            continue;
        } else if c == '\'' && (chars.get(i + 2) == Some(&'\'') || next == Some('\\')) {
            // A char literal ('x', '\n'); a lifetime ('a) is left alone.
            i += 1;
            while i < chars.len() && chars[i] != '\'' {
                i += if chars[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("' '");
            continue;
        } else {
            out.push(c);
            i += 1;
            continue;
        }
    }
    out
}

fn identifier(text: &str) -> String {
    text.trim_start()
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect()
}

/// The first segment of every item of a `{…}` group starting at `text`
/// (after its `{`): `{a::X, b::{Y, Z}, c}` gives a, b and c.
fn group_heads(text: &str) -> Vec<String> {
    let mut heads = Vec::new();
    let mut depth = 0;
    let mut item_start = true;
    for (k, c) in text.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => break,
            '}' => depth -= 1,
            ',' if depth == 0 => item_start = true,
            c if item_start && !c.is_whitespace() => {
                heads.push(identifier(&text[k..]));
                item_start = false;
            }
            _ => {}
        }
    }
    heads
}

/// The top-level modules a file's code names, through `crate::` (groups
/// too, across lines) or through as many `super::` as reach the crate root
/// from a file `depth` modules deep, with the line of each first use.
/// Names that are not modules (`super::*`, items) are the caller's to drop.
fn uses(text: &str, depth: usize) -> BTreeMap<String, usize> {
    let code = code_only(text);
    let line_of = |at: usize| code[..at].matches('\n').count() + 1;
    let mut found = BTreeMap::new();
    let mut note = |name: String, at: usize| {
        if !name.is_empty() {
            found.entry(name).or_insert_with(|| line_of(at));
        }
    };
    for (at, _) in code.match_indices("crate::") {
        // Not the tail of another path (`$crate::`, `my_crate::`).
        if code[..at]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == '$')
        {
            continue;
        }
        let after = code[at + "crate::".len()..].trim_start();
        if let Some(group) = after.strip_prefix('{') {
            for head in group_heads(group) {
                note(head, at);
            }
        } else {
            note(identifier(after), at);
        }
    }
    for (at, _) in code.match_indices("super::") {
        if code[..at].ends_with("super::") {
            continue; // counted from the first of a chain
        }
        let mut rest = &code[at..];
        let mut ups = 0;
        while let Some(r) = rest.strip_prefix("super::") {
            ups += 1;
            rest = r.trim_start();
        }
        if ups >= depth {
            if let Some(group) = rest.strip_prefix('{') {
                for head in group_heads(group) {
                    note(head, at);
                }
            } else {
                note(identifier(rest), at);
            }
        }
    }
    found
}

/// How many modules deep a file's top level is: `src/api.rs` and
/// `src/api/mod.rs` are 1, `src/api/jobs.rs` 2, and so on.
fn depth(root: &Path, file: &Path) -> usize {
    let relative = file.strip_prefix(root).unwrap_or(file);
    let parts = relative.components().count();
    if relative.file_name().is_some_and(|n| n == "mod.rs") {
        parts - 1
    } else {
        parts
    }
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
            for (used, line) in uses(&text, depth(&root, &file)) {
                // Only modules count (`super::*` and items are not).
                let is_module = rule.contains_key(&used);
                if is_module && used != *module && !allowed.contains(&used) {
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
fn the_checker_sees_paths_groups_and_ignores_comments_and_strings() {
    let text = "use crate::jobs::Store;\n// crate::api is only mentioned\nlet x = crate::{geo::A, terrain};\n/// [`crate::config`]\nlet s = \"crate::plot // no\"; /* crate::cli */\nuse crate::{\n    optim::{Budget, run},\n    planning::X,\n};\nlet c = '\"'; use crate::export;\n";
    let found: Vec<String> = uses(text, 2).into_keys().collect();
    assert_eq!(
        found,
        ["export", "geo", "jobs", "optim", "planning", "terrain"]
    );
    // From a module's own file, one `super::` is the crate root.
    let found: Vec<String> = uses("use super::jobs::Store; use super::*;", 1)
        .into_keys()
        .collect();
    assert_eq!(found, ["jobs"]);
    // From two deep, one `super::` stays inside the module.
    assert!(uses("use super::jobs::X;", 2).is_empty());
    assert_eq!(
        uses("use super::super::jobs::X;", 2)
            .into_keys()
            .collect::<Vec<_>>(),
        ["jobs"]
    );
    let rule = rule("//! | `a` | b, c |\n//! | `d` | |\n");
    assert_eq!(rule["a"].iter().collect::<Vec<_>>(), ["b", "c"]);
    assert!(rule["d"].is_empty());
    let root = Path::new("/src");
    assert_eq!(depth(root, Path::new("/src/api/mod.rs")), 1);
    assert_eq!(depth(root, Path::new("/src/config.rs")), 1);
    assert_eq!(depth(root, Path::new("/src/jobs/store/sqlite.rs")), 3);
}
