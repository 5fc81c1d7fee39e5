//! Every relative link in `README.md` and `docs/*.md` resolves: the file (or
//! folder) it names exists, and a `#anchor` names a heading of the target
//! page (GitHub's anchor slugs: lower case, punctuation dropped, spaces to
//! hyphens, `-1`, `-2` ... for repeated headings). Links to other sites
//! (`https:` and the like) are not followed. Links inside code (fenced
//! blocks, indented blocks, inline spans) are not links and are skipped.
//!
//! Plain string parsing, no Markdown crate: inline links `[text](target)`
//! and images `![alt](target)`, the link text possibly over several lines.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The Markdown pages checked: the README and every page of docs/.
fn pages() -> Vec<PathBuf> {
    let mut out = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("read docs/")
        .map(|e| e.expect("docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    out.extend(docs);
    out
}

/// The page's text with code blanked out (fenced and indented code blocks,
/// inline code spans), line structure kept so that line numbers stay true.
fn prose(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut fence: Option<String> = None;
    let mut prev_blank = true;
    let mut in_indented = false;
    for line in text.split('\n') {
        let trimmed = line.trim_start();
        if let Some(f) = &fence {
            if trimmed.starts_with(f.as_str()) {
                fence = None;
            }
            out.push('\n');
            continue;
        }
        if trimmed.starts_with("```") || trimmed.starts_with("~~~") {
            fence = Some(trimmed[..3].to_string());
            out.push('\n');
            continue;
        }
        let blank = trimmed.is_empty();
        // An indented code block starts after a blank line (not inside a
        // list item, whose continuation lines are indented by 2 here).
        let indented = line.starts_with("    ") || line.starts_with('\t');
        if indented && (prev_blank || in_indented) && !blank {
            in_indented = true;
            out.push('\n');
            prev_blank = false;
            continue;
        }
        if !blank {
            in_indented = false;
        }
        prev_blank = blank;
        out.push_str(line);
        out.push('\n');
    }
    strip_code_spans(&out)
}

/// Blanks inline code spans (a run of backticks to the next run of the same
/// length), within a paragraph: a span never crosses a blank line.
fn strip_code_spans(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for (k, para) in text.split("\n\n").enumerate() {
        if k > 0 {
            out.push_str("\n\n");
        }
        let chars: Vec<char> = para.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            if chars[i] == '`' {
                let mut n = 0;
                while i + n < chars.len() && chars[i + n] == '`' {
                    n += 1;
                }
                // Find the closing run of exactly n backticks.
                let mut j = i + n;
                let mut close = None;
                while j < chars.len() {
                    if chars[j] == '`' {
                        let mut m = 0;
                        while j + m < chars.len() && chars[j + m] == '`' {
                            m += 1;
                        }
                        if m == n {
                            close = Some(j);
                            break;
                        }
                        j += m;
                    } else {
                        j += 1;
                    }
                }
                match close {
                    Some(j) => {
                        for c in &chars[i..j + n] {
                            out.push(if *c == '\n' { '\n' } else { ' ' });
                        }
                        i = j + n;
                    }
                    None => {
                        // An unmatched run is literal text.
                        for _ in 0..n {
                            out.push('`');
                        }
                        i += n;
                    }
                }
            } else {
                out.push(chars[i]);
                i += 1;
            }
        }
    }
    out
}

/// A link found in a page: its target and the line it is on.
#[derive(Debug, PartialEq)]
struct Link {
    target: String,
    line: usize,
}

/// The inline links and images of a page's prose: `](target)`, where the
/// `]` closes a `[` (the text may span lines). A target may carry a title
/// (`(file.md "title")`) or angle brackets (`(<file name.md>)`).
fn links(prose: &str) -> Vec<Link> {
    let bytes = prose.as_bytes();
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'\\' => {
                i += 2;
                continue;
            }
            b'[' => depth += 1,
            b']' if depth > 0 => {
                depth -= 1;
                if bytes.get(i + 1) == Some(&b'(') {
                    if let Some(len) = prose[i + 2..].find(')') {
                        let raw = prose[i + 2..i + 2 + len].trim();
                        let target = if let Some(r) = raw.strip_prefix('<') {
                            r.split('>').next().unwrap_or("").to_string()
                        } else {
                            raw.split_whitespace().next().unwrap_or("").to_string()
                        };
                        let line = prose[..i].matches('\n').count() + 1;
                        out.push(Link { target, line });
                        i += 2 + len;
                    }
                }
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// GitHub's anchor of a heading's text: lower case; letters, digits, `-`
/// and `_` kept, spaces to `-`, everything else dropped (after Markdown's
/// own markup: backticks, emphasis, link syntax).
fn slug(heading: &str) -> String {
    // A link in a heading keeps its text only.
    let mut text = String::new();
    let mut rest = heading;
    while let Some(open) = rest.find('[') {
        text.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        match (after.find("]("), after.find(')')) {
            (Some(close), Some(end)) if close < end => {
                text.push_str(&after[..close]);
                rest = &after[end + 1..];
            }
            _ => {
                text.push('[');
                rest = after;
            }
        }
    }
    text.push_str(rest);
    let mut out = String::new();
    for c in text.trim().chars() {
        if c.is_alphanumeric() || c == '_' || c == '-' {
            out.extend(c.to_lowercase());
        } else if c == ' ' {
            out.push('-');
        }
    }
    out
}

/// The anchors of a page: one per ATX heading (`#` to `######`) outside
/// code, repeated slugs numbered as GitHub numbers them.
fn anchors(text: &str) -> Vec<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::new();
    let mut fence = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with("```") || t.starts_with("~~~") {
            fence = !fence;
            continue;
        }
        if fence || line.starts_with("    ") {
            continue;
        }
        let hashes = t.chars().take_while(|&c| c == '#').count();
        if (1..=6).contains(&hashes) && t[hashes..].starts_with(' ') {
            let title = t[hashes..].trim().trim_end_matches('#').trim();
            let base = slug(title);
            let n = seen.entry(base.clone()).or_insert(0);
            out.push(if *n == 0 {
                base.clone()
            } else {
                format!("{base}-{n}")
            });
            *n += 1;
        }
    }
    out
}

/// A link with a scheme (`https:`, `mailto:`) or to another host (`//`).
fn is_external(target: &str) -> bool {
    if target.starts_with("//") {
        return true;
    }
    match target.split_once(':') {
        Some((scheme, _)) => {
            !scheme.is_empty()
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "+.-".contains(c))
        }
        None => false,
    }
}

/// Percent-decodes the few escapes a relative link may use (`%20`).
fn decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok();
            if let Some(b) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Every broken link of `page` (whose text is `text`), as
/// "page:line: target: why".
fn broken_links(page: &Path, text: &str) -> Vec<String> {
    let dir = page.parent().unwrap_or(Path::new("."));
    let shown = page
        .strip_prefix(root())
        .unwrap_or(page)
        .display()
        .to_string();
    let mut out = Vec::new();
    for Link { target, line } in links(&prose(text)) {
        if target.is_empty() {
            out.push(format!("{shown}:{line}: empty link target"));
            continue;
        }
        if is_external(&target) {
            continue;
        }
        let (file, anchor) = match target.split_once('#') {
            Some((f, a)) => (f, Some(a)),
            None => (target.as_str(), None),
        };
        let file = decode(file);
        let resolved = if file.is_empty() {
            page.to_path_buf()
        } else if let Some(abs) = file.strip_prefix('/') {
            root().join(abs)
        } else {
            dir.join(&file)
        };
        if !resolved.exists() {
            out.push(format!("{shown}:{line}: {target}: no such file"));
            continue;
        }
        if let Some(anchor) = anchor {
            if resolved.extension().is_none_or(|e| e != "md") {
                continue;
            }
            let target_text = if file.is_empty() {
                text.to_string()
            } else {
                match std::fs::read_to_string(&resolved) {
                    Ok(t) => t,
                    Err(e) => {
                        out.push(format!("{shown}:{line}: {target}: cannot read: {e}"));
                        continue;
                    }
                }
            };
            let want = decode(anchor).to_lowercase();
            if !anchors(&target_text).contains(&want) {
                out.push(format!(
                    "{shown}:{line}: {target}: no heading with anchor #{want}"
                ));
            }
        }
    }
    out
}

#[test]
fn every_relative_link_in_the_readme_and_docs_resolves() {
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).expect("read page");
        checked += links(&prose(&text)).len();
        broken.extend(broken_links(&page, &text));
    }
    assert!(
        checked > 50,
        "only {checked} links found: is the parser broken?"
    );
    assert!(
        broken.is_empty(),
        "{} broken link(s):\n{}",
        broken.len(),
        broken.join("\n")
    );
}

#[test]
fn github_slugs() {
    assert_eq!(
        slug("Solve speed: where the time goes, and what was tried"),
        "solve-speed-where-the-time-goes-and-what-was-tried"
    );
    assert_eq!(
        slug("The flagship's knee damping, 0 to 3.5 N m s/rad"),
        "the-flagships-knee-damping-0-to-35-n-m-srad"
    );
    assert_eq!(slug("1. The problem"), "1-the-problem");
    assert_eq!(slug("`muscles.<muscle>`"), "musclesmuscle");
    assert_eq!(slug("Files `run` writes"), "files-run-writes");
    assert_eq!(slug("See [usage](usage.md) too"), "see-usage-too");
    assert_eq!(
        anchors("# A\n\n## A\n\n```\n# not a heading\n```\n\n### A\n"),
        ["a", "a-1", "a-2"]
    );
}

/// The checker fails on what it must fail on: a missing file, a missing
/// anchor (in the page itself and in another), and it ignores code.
#[test]
fn the_checker_finds_broken_links_and_skips_code() {
    let page = root().join("docs").join("usage.md");
    let text =
        "# Title\n\n## Exit codes\n\nSee [the codes](#exit-codes), [the\nREADME](../README.md), \
                [results](results.md#energy) and ![a figure](figures/angles.png).\n\n\
                Broken: [gone](no-such-page.md), [bad anchor](#no-such-heading),\n\
                [elsewhere](results.md#no-such-heading).\n\n\
                Not links: `[x](missing.md)` and\n\n    [y](missing-too.md)\n\n\
                ```text\n[z](missing-three.md)\n```\n\n[web](https://example.org/x.md)\n";
    let broken = broken_links(&page, text);
    assert_eq!(broken.len(), 3, "{broken:#?}");
    assert!(
        broken[0].contains("no-such-page.md: no such file"),
        "{broken:#?}"
    );
    assert!(broken[0].starts_with("docs/usage.md:8:"), "{broken:#?}");
    assert!(broken[1].contains("#no-such-heading"), "{broken:#?}");
    assert!(
        broken[2].contains("results.md#no-such-heading"),
        "{broken:#?}"
    );
    assert_eq!(links(&prose(text)).len(), 8);
}
