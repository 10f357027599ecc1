//! The README's dependency table is true: every `crate::` reference in
//! `src/` is an edge the table allows, every module is in the table, and
//! the modules form no cycle.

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
        let refs = references(&text);
        let entry = graph.entry(node.clone()).or_default();
        entry.extend(refs.into_iter().filter(|r| *r != node));
    }
    graph
}

/// The README's table: module → the modules it may use (`None`: any).
fn readme_table() -> BTreeMap<String, Option<BTreeSet<String>>> {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let section = readme
        .split("\n## Architecture")
        .nth(1)
        .expect("README has an Architecture section");
    let mut table = BTreeMap::new();
    for line in section.lines().take_while(|l| !l.starts_with("## ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 5 || !cells[1].starts_with('`') {
            continue;
        }
        let names = |cell: &str| -> BTreeSet<String> {
            cell.split(',')
                .map(|n| n.trim().trim_matches('`').to_string())
                .filter(|n| !n.is_empty() && n != "—")
                .collect()
        };
        let may_use = match cells[3] {
            "all" => None,
            cell => Some(names(cell)),
        };
        for module in names(cells[1]) {
            table.insert(module, may_use.clone());
        }
    }
    assert!(
        table.len() > 10,
        "the dependency table was not found: {table:?}"
    );
    table
}

#[test]
fn every_dependency_is_in_the_readme_table() {
    let table = readme_table();
    let mut wrong = Vec::new();
    for (module, uses) in code_graph() {
        let Some(allowed) = table.get(&module) else {
            wrong.push(format!(
                "`{module}` is not in the README's dependency table"
            ));
            continue;
        };
        for used in uses {
            if allowed.as_ref().is_some_and(|a| !a.contains(&used)) {
                wrong.push(format!(
                    "`{module}` uses `{used}`, which the table does not allow"
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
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
