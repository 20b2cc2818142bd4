//! The README, the guide and `docs/results.md` link to files of the repository (figures,
//! examples, scripts, each other): every relative link must name a file or folder that
//! exists, so that moving a chapter or a figure cannot leave a dead link behind.

use std::path::{Path, PathBuf};

/// The relative link targets of a markdown text (`[text](target)`, `![alt](target)`),
/// without anchors; web links and in-page anchors are left out.
fn relative_links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let tail = &rest[i + 2..];
            let Some(end) = tail.find(')') else { break };
            let target = tail[..end].split('#').next().unwrap_or("");
            if !target.is_empty() && !target.contains("://") && !target.starts_with("mailto:") {
                out.push(target.to_string());
            }
            rest = &tail[end..];
        }
    }
    out
}

#[test]
fn every_relative_link_of_the_docs_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut pages: Vec<PathBuf> = vec![
        root.join("README.md"),
        root.join("docs/results.md"),
        root.join("docs/ARCHITECTURE.md"),
    ];
    let guide = root.join("docs/guide");
    let mut chapters: Vec<PathBuf> = std::fs::read_dir(&guide)
        .expect("docs/guide exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    chapters.sort();
    assert!(
        chapters.len() >= 9,
        "the guide has its chapters: {chapters:?}"
    );
    pages.extend(chapters);
    let mut dead = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for target in relative_links(&text) {
            checked += 1;
            let path = page.parent().unwrap().join(&target);
            if !path.exists() {
                dead.push(format!("{}: {target}", page.display()));
            }
        }
    }
    assert!(dead.is_empty(), "dead links:\n{}", dead.join("\n"));
    assert!(
        checked >= 30,
        "only {checked} links found: the parser is broken"
    );
}

#[test]
fn the_readme_stays_short_and_every_chapter_is_linked() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(
        lines <= 300,
        "README.md has {lines} lines; the rest belongs in docs/guide"
    );
    for entry in std::fs::read_dir(root.join("docs/guide")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(
            readme.contains(&format!("docs/guide/{name}")),
            "README.md does not link the chapter {name}"
        );
    }
}

#[test]
fn the_link_parser_finds_links_and_skips_code_and_the_web() {
    let text = "see [a](docs/a.md#x) and ![f](f.png)\n```\n[no](code.md)\n```\n[w](https://x.org) [h](#here)";
    assert_eq!(relative_links(text), vec!["docs/a.md", "f.png"]);
}
