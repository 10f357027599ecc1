//! The dependency table of `docs/architecture.md` is exact: every
//! `crate::` reference in the code of `src/` is an edge the table allows,
//! every edge the table allows is one the code uses, every module is in
//! the table and every module of the table exists, and the modules form
//! no cycle. Comments do not count: a doc link to another module is a
//! cross-reference for the reader, not a use.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The module a source file belongs to: its top-level module, except that
/// `learned::train` (which uses the planner registry) is a node of its own.
fn node_of(file: &Path) -> Option<String> {
    let rel = file.strip_prefix(root().join("src")).ok()?;
    let parts: Vec<String> = rel
        .with_extension("")
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    match parts.as_slice() {
        [only] if only == "lib" || only == "main" => None,
        [learned, train, ..] if learned == "learned" && train == "train" => {
            Some("learned::train".into())
        }
        [top, ..] => Some(top.clone()),
        [] => None,
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The modules a file's text names through `crate::`, braces included.
fn references(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + "crate::".len()..];
        let names: Vec<&str> = match rest.strip_prefix('{') {
            Some(group) => top_level_items(group),
            None => vec![rest],
        };
        for name in names {
            let path: String = name
                .trim()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let mut segments = path.split("::").filter(|s| !s.is_empty());
            match (segments.next(), segments.next()) {
                (Some("learned"), Some("train")) => out.insert("learned::train".into()),
                (Some("self") | None, _) => false,
                (Some(top), _) => out.insert(top.to_string()),
            };
        }
    }
    out
}

/// The text with every `//` comment (doc comments included) cut off at
/// its line's end; a `//` inside a string literal is kept.
fn without_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let (mut in_string, mut escaped, mut cut) = (false, false, line.len());
        let mut chars = line.char_indices();
        while let Some((i, c)) = chars.next() {
            match c {
                _ if escaped => escaped = false,
                '\\' => escaped = true,
                // The character literal '"' opens no string.
                '\'' if !in_string && line[i..].starts_with("'\"'") => {
                    chars.nth(1);
                }
                '"' => in_string = !in_string,
                '/' if !in_string && line[i..].starts_with("//") => {
                    cut = i;
                    break;
                }
                _ => {}
            }
        }
        out.push_str(&line[..cut]);
        out.push('\n');
    }
    out
}

/// The comma-separated items of a `{…}` group up to its closing brace,
/// nested groups kept whole.
fn top_level_items(group: &str) -> Vec<&str> {
    let (mut items, mut depth, mut start) = (Vec::new(), 0, 0);
    for (i, c) in group.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => {
                items.push(&group[start..i]);
                return items;
            }
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&group[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(&group[start..]);
    items
}

/// The graph the code has: module → modules it names.
fn code_graph() -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in files {
        let Some(node) = node_of(&file) else { continue };
        let text = std::fs::read_to_string(&file).unwrap();
        let refs = references(&without_comments(&text));
        let entry = graph.entry(node.clone()).or_default();
        entry.extend(refs.into_iter().filter(|r| *r != node));
    }
    graph
}

const TABLE_FILE: &str = "docs/architecture.md";
const TABLE_SECTION: &str = "\n## Modules\n";

/// The table of `docs/architecture.md`'s "Modules" section: module → the
/// modules it may use, one module per row.
fn documented_table() -> BTreeMap<String, BTreeSet<String>> {
    let doc = std::fs::read_to_string(root().join(TABLE_FILE)).unwrap();
    let section = doc
        .split(TABLE_SECTION)
        .nth(1)
        .unwrap_or_else(|| panic!("{TABLE_FILE} has no section{TABLE_SECTION}"));
    let mut table = BTreeMap::new();
    for line in section.lines().take_while(|l| !l.starts_with("## ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 5 || !cells[1].starts_with('`') {
            continue;
        }
        let module = cells[1].trim_matches('`');
        assert!(
            !module.contains(','),
            "{TABLE_FILE}: one module per row, not `{module}`"
        );
        let may_use: BTreeSet<String> = cells[3]
            .split(',')
            .map(|n| n.trim().trim_matches('`').to_string())
            .filter(|n| !n.is_empty() && n != "—")
            .collect();
        let earlier = table.insert(module.to_string(), may_use);
        assert!(earlier.is_none(), "{TABLE_FILE}: `{module}` has two rows");
    }
    assert!(
        table.len() > 10,
        "the dependency table of {TABLE_FILE} was not found: {table:?}"
    );
    table
}

/// What is wrong between the table and the code's graph, one line each.
fn table_errors(
    table: &BTreeMap<String, BTreeSet<String>>,
    code: &BTreeMap<String, BTreeSet<String>>,
) -> Vec<String> {
    let mut wrong = Vec::new();
    for (module, uses) in code {
        let Some(allowed) = table.get(module) else {
            wrong.push(format!("`{module}` is not in the table"));
            continue;
        };
        for used in uses.difference(allowed) {
            wrong.push(format!(
                "`{module}` uses `{used}`, which the table does not allow"
            ));
        }
        for unused in allowed.difference(uses) {
            wrong.push(format!(
                "`{module}` may use `{unused}` by the table but never does"
            ));
        }
    }
    for module in table.keys().filter(|m| !code.contains_key(*m)) {
        wrong.push(format!("`{module}` is in the table but not in src/"));
    }
    wrong
}

#[test]
fn the_dependency_table_is_exact() {
    let wrong = table_errors(&documented_table(), &code_graph());
    assert!(
        wrong.is_empty(),
        "{TABLE_FILE} disagrees with src/:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_table_check_flags_a_forbidden_use_an_unused_allowance_and_a_missing_module() {
    let set =
        |names: &[&str]| -> BTreeSet<String> { names.iter().map(|n| n.to_string()).collect() };
    let table: BTreeMap<String, BTreeSet<String>> = [
        ("a".to_string(), set(&["b", "c"])),
        ("b".to_string(), set(&[])),
        ("gone".to_string(), set(&[])),
    ]
    .into();
    let code: BTreeMap<String, BTreeSet<String>> = [
        ("a".to_string(), set(&["b", "d"])),
        ("b".to_string(), set(&[])),
        ("new".to_string(), set(&[])),
    ]
    .into();
    assert_eq!(
        table_errors(&table, &code),
        [
            "`a` uses `d`, which the table does not allow",
            "`a` may use `c` by the table but never does",
            "`new` is not in the table",
            "`gone` is in the table but not in src/",
        ]
    );
}

#[test]
fn modules_form_no_cycle() {
    let graph = code_graph();
    // Depth-first search; a module met again on the current path closes a cycle.
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == node) {
            let mut cycle = path[i..].to_vec();
            cycle.push(node.to_string());
            return Some(cycle);
        }
        if !done.insert(node.to_string()) {
            return None;
        }
        path.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(c) = visit(next, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        None
    }
    let mut done = BTreeSet::new();
    for node in graph.keys() {
        if let Some(cycle) = visit(node, &graph, &mut Vec::new(), &mut done) {
            panic!("dependency cycle: {}", cycle.join(" → "));
        }
    }
}

#[test]
fn the_reference_scanner_sees_braces_and_inline_paths() {
    let refs = references(
        "use crate::{geometry::{ConvexPolygon, Vec2}, world};\nlet x = crate::learned::train::run();\nuse crate::util::Fnv1a;",
    );
    let want: BTreeSet<String> = ["geometry", "learned::train", "util", "world"]
        .map(String::from)
        .into();
    assert_eq!(refs, want);
}

#[test]
fn comments_are_not_uses_but_strings_with_slashes_are_code() {
    let text = "/// See [`crate::env`].\nuse crate::world; // not crate::sweep\nlet u = \"http://x\"; let q = '\"'; crate::util::f(); // crate::report\n//! crate::plots\n";
    let want: BTreeSet<String> = ["util", "world"].map(String::from).into();
    assert_eq!(references(&without_comments(text)), want);
}
