//! The documentation stands on its own: every link and image of README.md
//! and `docs/*.md` points at a file of the repository (and, with a `#`,
//! at a heading of that file), and no page cites a document the
//! repository does not hold.

use std::collections::BTreeSet;
use std::path::{Component, Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and every `docs/*.md`, as paths relative to the root.
fn pages() -> Vec<PathBuf> {
    let mut pages = vec![PathBuf::from("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("the repository has a docs/ folder")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .map(|p| p.strip_prefix(root()).unwrap().to_path_buf())
        .collect();
    docs.sort();
    pages.extend(docs);
    pages
}

/// The page's lines outside fenced code blocks.
fn lines_outside_fences(text: &str) -> Vec<&str> {
    let mut in_fence = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
        } else if !in_fence {
            out.push(line);
        }
    }
    out
}

/// The page's lines outside fenced code blocks, with inline code spans
/// blanked: links are read only from the prose.
fn prose_lines(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in lines_outside_fences(text) {
        let mut prose = String::with_capacity(line.len());
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
            }
            prose.push(if in_code && c != '`' { ' ' } else { c });
        }
        out.push(prose);
    }
    out
}

/// The targets of the inline links `[text](target)` and images
/// `![alt](target)` of a page, a title after the target dropped.
fn link_targets(text: &str) -> Vec<String> {
    let mut targets = Vec::new();
    for line in prose_lines(text) {
        let mut rest = line.as_str();
        while let Some(i) = rest.find("](") {
            let before = &rest[..i];
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            if before.contains('[') {
                let target = after[..end].split_whitespace().next().unwrap_or("");
                targets.push(target.to_string());
            }
            rest = &after[end..];
        }
    }
    targets
}

/// GitHub's anchor of a heading: lower case, spaces to hyphens, every
/// character but letters, digits, hyphens and underscores dropped.
fn anchor_of(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// The anchors of a page's headings.
fn anchors(text: &str) -> BTreeSet<String> {
    lines_outside_fences(text)
        .into_iter()
        .filter(|l| l.starts_with('#'))
        .map(|l| anchor_of(l.trim_start_matches('#').replace('`', "").as_str()))
        .collect()
}

/// `base/relative`, `..` and `.` resolved without touching the disk; `None`
/// when it climbs above the repository's root.
fn resolve(base: &Path, relative: &str) -> Option<PathBuf> {
    let mut out = PathBuf::new();
    for part in base.join(relative).components() {
        match part {
            Component::ParentDir => {
                if !out.pop() {
                    return None;
                }
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    Some(out)
}

/// What is wrong with a page's links, one line each.
fn broken_links(page: &Path, text: &str) -> Vec<String> {
    let mut wrong = Vec::new();
    let dir = page.parent().unwrap_or(Path::new(""));
    for target in link_targets(text) {
        if target.contains("://") || target.starts_with("mailto:") {
            wrong.push(format!(
                "{}: links outside the repository: {target}",
                page.display()
            ));
            continue;
        }
        let (path, anchor) = match target.split_once('#') {
            Some((p, a)) => (p, Some(a)),
            None => (target.as_str(), None),
        };
        if path.is_empty() {
            if let Some(anchor) = anchor.filter(|a| !anchors(text).contains(*a)) {
                wrong.push(format!(
                    "{}: #{anchor}: the page has no such heading",
                    page.display()
                ));
            }
            continue;
        }
        let Some(file) = resolve(dir, path).filter(|f| root().join(f).exists()) else {
            wrong.push(format!(
                "{}: {target} is not a path inside the repository",
                page.display()
            ));
            continue;
        };
        if let Some(anchor) = anchor {
            let is_markdown = file.extension().is_some_and(|e| e == "md");
            let headings = std::fs::read_to_string(root().join(&file))
                .map(|t| anchors(&t))
                .unwrap_or_default();
            if !is_markdown || !headings.contains(anchor) {
                wrong.push(format!(
                    "{}: {target}: {} has no heading #{anchor}",
                    page.display(),
                    file.display()
                ));
            }
        }
    }
    wrong
}

/// Words that cite a document the repository does not hold.
const OUTSIDE_DOCUMENTS: [&str; 2] = ["SPEC.md", "SPEC"];

#[test]
fn every_link_of_the_readme_and_the_docs_resolves_inside_the_repository() {
    let mut wrong = Vec::new();
    let mut links = 0;
    for page in pages() {
        let text = std::fs::read_to_string(root().join(&page)).unwrap();
        links += link_targets(&text).len();
        wrong.extend(broken_links(&page, &text));
    }
    assert!(links > 20, "only {links} links found: is the parser blind?");
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// The lines of a page that cite a document outside the repository.
fn outside_citations(page: &Path, text: &str) -> Vec<String> {
    let mut wrong = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let words: Vec<&str> = line
            .split(|c: char| !(c.is_alphanumeric() || c == '.' || c == '_'))
            .map(|w| w.trim_end_matches('.'))
            .collect();
        for name in OUTSIDE_DOCUMENTS {
            if words.contains(&name) {
                wrong.push(format!("{}:{}: cites {name}", page.display(), n + 1));
            }
        }
    }
    wrong
}

/// Every text file of the repository's code, configurations and records
/// (this test's own file aside, whose samples cite on purpose).
fn text_files() -> Vec<PathBuf> {
    const FOLDERS: [&str; 8] = [
        "src",
        "tests",
        "benches",
        "planners",
        "scenarios",
        "python",
        "fuzz",
        "scripts",
    ];
    const EXTENSIONS: [&str; 6] = ["rs", "toml", "md", "py", "sh", "txt"];
    let mut files = pages();
    let mut stack: Vec<PathBuf> = FOLDERS.iter().map(|f| root().join(f)).collect();
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for path in entries.map(|e| e.unwrap().path()) {
            let name = path.file_name().unwrap().to_string_lossy();
            if path.is_dir() && !["target", "corpus", "artifacts"].contains(&name.as_ref()) {
                stack.push(path);
            } else if path
                .extension()
                .is_some_and(|e| EXTENSIONS.iter().any(|x| e == *x))
            {
                files.push(path.strip_prefix(root()).unwrap().to_path_buf());
            }
        }
    }
    files.retain(|f| f != Path::new("tests/it/docs.rs"));
    files.sort();
    files
}

#[test]
fn no_file_cites_a_document_outside_the_repository() {
    let mut wrong = Vec::new();
    let files = text_files();
    assert!(
        files.iter().any(|f| f.starts_with("src")) && files.len() > 50,
        "only {} files found",
        files.len()
    );
    for page in files {
        let text = std::fs::read_to_string(root().join(&page)).unwrap();
        wrong.extend(outside_citations(&page, &text));
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    let sample = "As ../shared/SPEC.md says,\nthe SPEC's default.\nA SPECTRUM of specs.\n";
    assert_eq!(
        outside_citations(Path::new("x.md"), sample),
        ["x.md:1: cites SPEC.md", "x.md:2: cites SPEC"]
    );
}

#[test]
fn the_link_check_finds_links_and_images_and_flags_what_does_not_resolve() {
    let text = "# A title — with `code`\n\
                See [the table](results/table.md), ![reward](results/plots/reward.png \"title\")\n\
                and [a section](#a-title--with-code), [gone](docs/nowhere.md), [up](../x.md),\n\
                [no heading](README.md#nothing-here), [web](https://example.org), [here](#nowhere).\n\
                ```\n[in code](not/checked.md)\n# not a heading\n```\n\
                Inline `[code](not/either.md)` is not a link.\n";
    assert_eq!(
        link_targets(text),
        [
            "results/table.md",
            "results/plots/reward.png",
            "#a-title--with-code",
            "docs/nowhere.md",
            "../x.md",
            "README.md#nothing-here",
            "https://example.org",
            "#nowhere",
        ]
    );
    let page = Path::new("README.md");
    let wrong = broken_links(page, text);
    let want = [
        "README.md: docs/nowhere.md is not a path inside the repository",
        "README.md: ../x.md is not a path inside the repository",
        "README.md: README.md#nothing-here: README.md has no heading #nothing-here",
        "README.md: links outside the repository: https://example.org",
        "README.md: #nowhere: the page has no such heading",
    ];
    assert_eq!(wrong, want);
}

#[test]
fn anchors_follow_github() {
    assert_eq!(anchor_of("Bird's-eye view"), "birds-eye-view");
    assert_eq!(
        anchor_of("Where to Look Next — a benchmark"),
        "where-to-look-next--a-benchmark"
    );
    assert_eq!(
        anchor_of("The 2021 sensor window"),
        "the-2021-sensor-window"
    );
}

/// Every number that a page quotes from a committed results folder is in a
/// quote (`<!--wtln QUERY-->…<!--/wtln-->`) that `wtln report --docs`
/// writes from the folder's rows: here each page's quotes are rewritten
/// from the committed data and must come out as they stand.
#[test]
fn every_quoted_number_is_what_the_committed_data_say() {
    let mut quotes = 0;
    for page in pages() {
        let text = std::fs::read_to_string(root().join(&page)).unwrap();
        quotes += text.matches("<!--wtln ").count();
        let rendered =
            wtln::report::quotes::render(&text, root(), &page.display().to_string()).unwrap();
        if rendered != text {
            let (want, got): (Vec<&str>, Vec<&str>) =
                (rendered.lines().collect(), text.lines().collect());
            let line = want.iter().zip(&got).position(|(a, b)| a != b).unwrap_or(0);
            panic!(
                "{}:{}: a quote differs from the committed data (run `wtln report --docs {}`):\n  page: {}\n  data: {}",
                page.display(),
                line + 1,
                page.display(),
                got.get(line).unwrap_or(&""),
                want.get(line).unwrap_or(&"")
            );
        }
    }
    assert!(
        quotes > 20,
        "the README and docs quote their numbers through quotes ({quotes} found)"
    );
}
