//! The documentation cannot go stale unnoticed.
//!
//! - Every `pathlight …` command line in a fenced code block of README.md, docs/*.md and
//!   scenes/README.md (joined over `\` continuations; a bare `pathlight`,
//!   `target/release/pathlight …` and `cargo run --release [-- …]` count too) is parsed by
//!   the CLI's own clap definition and then checked by `pathlight::cli::check`, the checks
//!   a render makes of its flags before it reads any file (the settings and pass plan that
//!   refuse combinations). A failure names the file and line.
//! - Placeholders: a word of upper-case letters, digits and `_` (SCENE, OUT, N), optionally
//!   ending in `...`, stands for a value; it is replaced by the example value that
//!   `PLACEHOLDERS` gives it, and a placeholder missing from that table is a failure.
//! - The README's table of `render` flags lists exactly the flags clap defines, with their
//!   short forms and clap's defaults.
//! - The README's examples block is the examples block of `pathlight --help`, line for line.
//! - Every relative link and image in those files exists, and so does the heading an
//!   `#anchor` names.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use clap::error::ErrorKind;
use clap::{CommandFactory, Parser};
use pathlight::cli::Cli;

/// What each placeholder word stands for in a documented command line.
const PLACEHOLDERS: &[(&str, &str)] = &[
    ("SCENE", "scene.scn"),
    ("OUT", "out.exr"),
    ("STATE", "s.plstate"),
    ("FILE", "file.plstate"),
    ("N", "64"),
    ("E", "0.01"),
    ("SECONDS", "30"),
    ("REF", "ref.exr"),
    ("DIR", "target/scale"),
];

/// The line of the README that the examples block follows.
const EXAMPLES_INTRO: &str = "`pathlight --help` ends with these examples:";

/// The line of the README that the flag table follows.
const FLAG_TABLE_INTRO: &str = "Every flag of `render`:";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The documentation files, relative to the repository root.
fn doc_files() -> Vec<PathBuf> {
    let mut files = vec![
        PathBuf::from("README.md"),
        PathBuf::from("scenes/README.md"),
    ];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .map(|p| PathBuf::from("docs").join(p.file_name().unwrap()))
        .collect();
    docs.sort();
    assert!(docs.len() >= 5, "expected the docs/ files, found {docs:?}");
    files.extend(docs);
    files
}

fn read(rel: &Path) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{}: {e}", rel.display()))
}

/// The shell lines of the fenced code blocks of `text` (blocks of no language or of `sh`,
/// `bash`, `shell`, `console`), `\` continuations joined, each with the number of its
/// first line.
fn shell_lines(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_block = false;
    let mut shell = false;
    let mut pending: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let t = line.trim_start();
        if let Some(info) = t.strip_prefix("```") {
            if in_block {
                in_block = false;
                if let Some(p) = pending.take() {
                    out.push(p);
                }
            } else {
                in_block = true;
                shell = matches!(info.trim(), "" | "sh" | "bash" | "shell" | "console");
            }
            continue;
        }
        if !in_block || !shell {
            continue;
        }
        let (start, mut joined) = pending.take().unwrap_or((n, String::new()));
        let body = t.strip_prefix("$ ").unwrap_or(t);
        match body.strip_suffix('\\') {
            Some(head) => {
                joined.push_str(head);
                joined.push(' ');
                pending = Some((start, joined));
            }
            None => {
                joined.push_str(body);
                out.push((start, joined));
            }
        }
    }
    out
}

/// A shell word or an operator that separates commands.
#[derive(Debug, PartialEq)]
enum Word {
    Text(String),
    Op,
}

/// Splits a shell line into words (quotes removed) and command separators (`&&`, `||`,
/// `;`, `|`, `&`); a `#` that starts a word starts a comment; a redirection ends the
/// command.
fn words(line: &str) -> Vec<Word> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut started = false;
    let mut chars = line.chars().peekable();
    let flush = |cur: &mut String, started: &mut bool, out: &mut Vec<Word>| {
        if *started {
            out.push(Word::Text(std::mem::take(cur)));
            *started = false;
        }
    };
    while let Some(c) = chars.next() {
        match c {
            ' ' | '\t' => flush(&mut cur, &mut started, &mut out),
            '#' if !started => break,
            '\'' => {
                started = true;
                for d in chars.by_ref() {
                    if d == '\'' {
                        break;
                    }
                    cur.push(d);
                }
            }
            '"' => {
                started = true;
                while let Some(d) = chars.next() {
                    match d {
                        '"' => break,
                        '\\' => {
                            if let Some(e) = chars.next() {
                                cur.push(e);
                            }
                        }
                        _ => cur.push(d),
                    }
                }
            }
            '&' | '|' | ';' => {
                flush(&mut cur, &mut started, &mut out);
                if matches!(chars.peek(), Some(&d) if d == c) {
                    chars.next();
                }
                out.push(Word::Op);
            }
            '>' | '<' => {
                // A redirection: the rest of this command is not its arguments.
                flush(&mut cur, &mut started, &mut out);
                out.push(Word::Op);
                while let Some(&d) = chars.peek() {
                    if matches!(d, '&' | '|' | ';') {
                        break;
                    }
                    chars.next();
                }
            }
            _ => {
                started = true;
                cur.push(c);
            }
        }
    }
    flush(&mut cur, &mut started, &mut out);
    out
}

/// The pathlight argument lists (without the program name) that a shell line runs.
fn invocations(line: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut cmd: Vec<String> = Vec::new();
    let mut words = words(line);
    words.push(Word::Op);
    for w in words {
        match w {
            Word::Text(t) => cmd.push(t),
            Word::Op => {
                if let Some(args) = pathlight_args(&cmd) {
                    out.push(args);
                }
                cmd.clear();
            }
        }
    }
    out
}

/// The arguments of `cmd` if it runs pathlight: `pathlight …`, `…/pathlight …`, or
/// `cargo run --release [-- …]` (environment assignments before it skipped).
fn pathlight_args(cmd: &[String]) -> Option<Vec<String>> {
    let is_assignment = |w: &String| {
        w.split_once('=').is_some_and(|(k, _)| {
            !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
    };
    let cmd: Vec<&String> = cmd.iter().skip_while(|w| is_assignment(w)).collect();
    let first = cmd.first()?;
    if first.as_str() == "pathlight" || first.ends_with("/pathlight") {
        return Some(cmd[1..].iter().map(|s| s.to_string()).collect());
    }
    if first.as_str() == "cargo" && cmd.get(1).is_some_and(|w| w.as_str() == "run") {
        return Some(match cmd.iter().position(|w| w.as_str() == "--") {
            Some(i) => cmd[i + 1..].iter().map(|s| s.to_string()).collect(),
            None => Vec::new(),
        });
    }
    None
}

/// Whether `w` is a placeholder word (see the module docs).
fn is_placeholder(w: &str) -> bool {
    let w = w.strip_suffix("...").unwrap_or(w);
    w.chars().next().is_some_and(|c| c.is_ascii_uppercase())
        && w.chars()
            .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
}

/// `args` with each placeholder replaced by its example value; `Err` names an unknown one.
fn substitute(args: &[String]) -> Result<Vec<String>, String> {
    args.iter()
        .map(|a| {
            if !is_placeholder(a) {
                return Ok(a.clone());
            }
            let key = a.strip_suffix("...").unwrap_or(a);
            PLACEHOLDERS
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, v)| v.to_string())
                .ok_or_else(|| format!("unknown placeholder {a} (add it to PLACEHOLDERS)"))
        })
        .collect()
}

/// Parses and checks one argument list as the binary would before reading any file.
fn check_command(args: &[String]) -> Result<(), String> {
    let args = substitute(args)?;
    let argv = std::iter::once("pathlight".to_string()).chain(args);
    let cli = match Cli::try_parse_from(argv) {
        Ok(cli) => cli,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            return Ok(());
        }
        Err(e) => {
            let text = e.to_string();
            return Err(text.lines().next().unwrap_or("clap refused it").to_string());
        }
    };
    pathlight::cli::check(&cli).map_err(|e| format!("{e:#}"))
}

/// Every documented command line: (file, line, the line as written, its arguments).
fn documented_commands() -> Vec<(PathBuf, usize, String, Vec<String>)> {
    let mut out = Vec::new();
    for file in doc_files() {
        for (n, line) in shell_lines(&read(&file)) {
            for args in invocations(&line) {
                out.push((file.clone(), n, line.trim().to_string(), args));
            }
        }
    }
    out
}

#[test]
fn every_documented_command_line_is_accepted_by_the_cli() {
    let commands = documented_commands();
    let mut failures = Vec::new();
    for (file, n, line, args) in &commands {
        if let Err(e) = check_command(args) {
            failures.push(format!("{}:{n}: `{line}`: {e}", file.display()));
        }
    }
    println!("{} documented command lines checked", commands.len());
    assert!(
        failures.is_empty(),
        "documented command lines the CLI refuses:\n{}",
        failures.join("\n")
    );
    // The extraction itself must find what is there: the quick start's bare render, and
    // dozens of lines in all.
    assert!(
        commands
            .iter()
            .any(|(f, _, l, a)| f == Path::new("README.md")
                && a.is_empty()
                && l.contains("cargo run --release")),
        "the quick start's `cargo run --release` was not found"
    );
    assert!(
        commands.len() >= 40,
        "only {} command lines found",
        commands.len()
    );
}

#[test]
fn the_extraction_and_the_check_can_fail() {
    // Continuations, separators, comments, placeholders and cargo run.
    let text = "```sh\nFOO=1 pathlight render a.scn \\\n    --spp 4 # note\nls && cargo run --release -- check\n```\n```rust\npathlight nonsense\n```\n";
    let lines = shell_lines(text);
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert_eq!(lines[0].0, 2);
    let inv: Vec<Vec<String>> = lines.iter().flat_map(|(_, l)| invocations(l)).collect();
    assert_eq!(
        inv,
        vec![
            vec![
                "render".to_string(),
                "a.scn".into(),
                "--spp".into(),
                "4".into()
            ],
            vec!["check".to_string()],
        ]
    );
    let v = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
    assert!(check_command(&v("render SCENE --spp N -o OUT")).is_ok());
    assert!(
        check_command(&v("render --spp N -o WHATEVER"))
            .unwrap_err()
            .contains("WHATEVER")
    );
    // Refused by clap, and by the settings resolution after parsing.
    assert!(check_command(&v("render --no-such-flag")).is_err());
    let e = check_command(&v("render --rr chapter --rr-depth 3")).unwrap_err();
    assert!(e.contains("--rr-depth"), "{e}");
    let e = check_command(&v("render --spp 8 --passes 0..16 --state s.plstate")).unwrap_err();
    assert!(e.contains("--passes"), "{e}");
    let e = check_command(&v("render --time 0")).unwrap_err();
    assert!(e.contains("--time"), "{e}");
    assert!(check_command(&v("render -o out.jpg")).is_err());
    assert!(check_command(&v("merge s0.plstate")).is_err());
}

/// The rows of the README's flag table: (flags named in the first column, the default column).
fn flag_table(readme: &str) -> Vec<(Vec<String>, String)> {
    let mut lines = readme.lines().skip_while(|l| l.trim() != FLAG_TABLE_INTRO);
    assert!(
        lines.next().is_some(),
        "README: no line `{FLAG_TABLE_INTRO}`"
    );
    let rows: Vec<&str> = lines
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .collect();
    rows.iter()
        .map(|row| {
            let cells: Vec<&str> = row.split('|').map(str::trim).collect();
            let flags = cells[1]
                .split(|c: char| c == '`' || c == ',' || c.is_whitespace())
                .filter(|w| w.starts_with('-'))
                .map(String::from)
                .collect();
            (flags, cells[2].to_string())
        })
        .collect()
}

#[test]
fn the_readme_flag_table_lists_every_render_flag_and_no_other() {
    let readme = read(Path::new("README.md"));
    let rows = flag_table(&readme);
    let documented: BTreeSet<String> = rows.iter().flat_map(|(f, _)| f.clone()).collect();
    let cmd = Cli::command();
    let render = cmd.find_subcommand("render").expect("render subcommand");
    let mut defined = BTreeSet::new();
    let mut problems = Vec::new();
    for arg in render.get_arguments() {
        let Some(long) = arg.get_long() else { continue };
        if long == "help" || arg.is_hide_set() {
            continue;
        }
        let long = format!("--{long}");
        defined.insert(long.clone());
        if let Some(s) = arg.get_short() {
            defined.insert(format!("-{s}"));
        }
        // clap's default must be the table's.
        for d in arg.get_default_values() {
            let d = d.to_string_lossy();
            let row = rows.iter().find(|(f, _)| f.contains(&long));
            if row.is_some_and(|(_, default)| !default.contains(d.as_ref())) {
                problems.push(format!(
                    "{long}: clap's default {d} is not in the table's default column"
                ));
            }
        }
    }
    for f in defined.difference(&documented) {
        problems.push(format!(
            "{f}: a render flag missing from the README's table"
        ));
    }
    for f in documented.difference(&defined) {
        problems.push(format!(
            "{f}: in the README's table, but render has no such flag"
        ));
    }
    assert!(
        rows.len() >= 20,
        "only {} rows found in the flag table",
        rows.len()
    );
    assert!(
        problems.is_empty(),
        "README flag table:\n{}",
        problems.join("\n")
    );
}

/// (command, description) of each example line, whitespace collapsed.
fn example(cmd: &str, desc: &str) -> (String, String) {
    let norm = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    (norm(cmd), norm(desc))
}

#[test]
fn the_readme_examples_are_the_help_examples() {
    let help = Cli::command()
        .get_after_help()
        .expect("pathlight --help has an examples block")
        .to_string();
    let from_help: Vec<(String, String)> = help
        .lines()
        .skip_while(|l| l.trim() != "Examples:")
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let l = l.trim();
            match l.find("  ") {
                Some(i) => example(&l[..i], &l[i..]),
                None => example(l, ""),
            }
        })
        .collect();
    let readme = read(Path::new("README.md"));
    let mut lines = readme.lines().skip_while(|l| !l.contains(EXAMPLES_INTRO));
    assert!(
        lines.next().is_some(),
        "README: no line with `{EXAMPLES_INTRO}`"
    );
    let from_readme: Vec<(String, String)> = lines
        .skip_while(|l| !l.starts_with("```"))
        .skip(1)
        .take_while(|l| !l.starts_with("```"))
        .map(|l| match l.split_once(" # ") {
            Some((c, d)) => example(c, d),
            None => example(l, ""),
        })
        .collect();
    assert!(from_help.len() >= 5, "help examples: {from_help:?}");
    for i in 0..from_readme.len().max(from_help.len()) {
        assert_eq!(
            from_readme.get(i),
            from_help.get(i),
            "example {}: the README's (left) and pathlight --help's (right) differ",
            i + 1
        );
    }
    // The render subcommand's help shows the same block.
    let cmd = Cli::command();
    let render_help = cmd
        .find_subcommand("render")
        .and_then(|r| r.get_after_help())
        .map(|h| h.to_string());
    assert_eq!(render_help.as_deref(), Some(help.as_str()));
}

/// GitHub's anchor of a heading: lower case, punctuation but `-` and `_` dropped, spaces
/// as `-`.
fn slug(heading: &str) -> String {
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

/// The anchors of the headings of a markdown text (outside code blocks).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut in_block = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
        } else if !in_block && line.starts_with('#') {
            out.insert(slug(line.trim_start_matches('#')));
        }
    }
    out
}

/// The link and image targets of a markdown text, with their line numbers (outside code
/// blocks and inline code).
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_block = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
            continue;
        }
        if in_block {
            continue;
        }
        // Inline code holds no links.
        let prose: String = line
            .split('`')
            .enumerate()
            .map(|(k, part)| if k % 2 == 0 { part } else { "" })
            .collect();
        let mut rest = prose.as_str();
        while let Some(j) = rest.find("](") {
            let after = &rest[j + 2..];
            let Some(end) = after.find(')') else { break };
            out.push((i + 1, after[..end].trim().to_string()));
            rest = &after[end..];
        }
    }
    out
}

#[test]
fn every_relative_link_and_image_exists() {
    let mut checked = 0;
    let mut broken = Vec::new();
    for file in doc_files() {
        let text = read(&file);
        let dir = file.parent().unwrap_or(Path::new(""));
        for (n, target) in links(&text) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (target.as_str(), None),
            };
            let rel = if path.is_empty() {
                file.clone()
            } else {
                dir.join(path)
            };
            let full = root().join(&rel);
            if !full.exists() {
                broken.push(format!(
                    "{}:{n}: {target}: {} does not exist",
                    file.display(),
                    rel.display()
                ));
                continue;
            }
            if let Some(a) = anchor
                && full.extension().is_some_and(|x| x == "md")
                && !anchors(&std::fs::read_to_string(&full).unwrap()).contains(a)
            {
                broken.push(format!(
                    "{}:{n}: {target}: no heading #{a} in {}",
                    file.display(),
                    rel.display()
                ));
            }
        }
    }
    println!("{checked} relative links and images checked");
    assert!(checked >= 20, "only {checked} links found");
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_link_check_can_fail() {
    let text = "See [a](missing.md), ![b](docs/images/denoise-strip.png), `[c](x.md)` and\n```\n[d](y.md)\n```\n[e](README.md#no-such-heading)";
    let found: Vec<String> = links(text).into_iter().map(|(_, t)| t).collect();
    assert_eq!(
        found,
        [
            "missing.md",
            "docs/images/denoise-strip.png",
            "README.md#no-such-heading"
        ]
    );
    assert!(!root().join("missing.md").exists());
    assert!(root().join("docs/images/denoise-strip.png").exists());
    assert_eq!(slug(" `--stats`"), "--stats");
    assert_eq!(
        slug(" Errors, warnings and dropped samples"),
        "errors-warnings-and-dropped-samples"
    );
    assert!(!anchors(&read(Path::new("README.md"))).contains("no-such-heading"));
}
