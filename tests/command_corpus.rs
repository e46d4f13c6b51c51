//! The command corpus (`tests/corpus/commands.toml`): hostile and legitimate inputs to the
//! commands beyond `talus run` (lab, analytic and shape studies, probes, resume, replot), each
//! with its expected outcome. Every case runs the binary in a fresh directory holding the
//! case's files and asserts: no panic; the exit status (0, or a failure); the substrings of
//! stderr (the file, the key, the reason) and of stdout; and, for a failure, that nothing in
//! the directory was written, changed or removed.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Deserialize)]
struct Corpus {
    case: Vec<Case>,
}

/// One command and what it must do. In `args` and file contents, `{dir}` is the case's
/// directory and `{repo}` the repository.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    /// What the case is about (printed with a failure).
    what: String,
    /// The command line after `talus`.
    args: Vec<String>,
    /// Files to write into the case's directory first: relative path to contents.
    #[serde(default)]
    files: BTreeMap<String, String>,
    /// Repository files or directories to copy into the case's directory first: relative
    /// destination to repository path.
    #[serde(default)]
    copy: BTreeMap<String, String>,
    /// Whether the command must succeed (exit 0) rather than fail.
    #[serde(default)]
    succeeds: bool,
    /// Substrings stderr must contain.
    #[serde(default)]
    stderr: Vec<String>,
    /// Substrings stdout must contain.
    #[serde(default)]
    stdout: Vec<String>,
}

const REPO: &str = env!("CARGO_MANIFEST_DIR");

fn expand(s: &str, dir: &Path) -> String {
    s.replace("{dir}", &dir.display().to_string())
        .replace("{repo}", REPO)
}

fn copy_tree(from: &Path, to: &Path) {
    if from.is_dir() {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            copy_tree(&e.path(), &to.join(e.file_name()));
        }
    } else {
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(from, to).unwrap_or_else(|e| panic!("{}: {e}", from.display()));
    }
}

/// Every file under `dir` with its bytes, by relative path.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                out.insert(p.strip_prefix(root).unwrap().join(""), Vec::new());
                walk(root, &p, out);
            } else {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Run one case; `None` when it behaved, else what went wrong.
fn run_case(c: &Case, dir: &Path) -> Option<String> {
    std::fs::create_dir_all(dir).unwrap();
    for (to, from) in &c.copy {
        copy_tree(&Path::new(REPO).join(from), &dir.join(to));
    }
    for (name, text) in &c.files {
        let p = dir.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, expand(text, dir)).unwrap();
    }
    let before = snapshot(dir);
    let args: Vec<String> = c.args.iter().map(|a| expand(a, dir)).collect();
    let out = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(&args)
        .current_dir(dir)
        .output()
        .expect("run talus");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    let code = out.status.code().unwrap_or(-1);
    if stderr.contains("panicked") {
        return Some(format!("panicked: {stderr}"));
    }
    if c.succeeds != (code == 0) {
        return Some(format!("exit {code}; stderr: {stderr}"));
    }
    for (stream, text, needles) in [
        ("stderr", &stderr, &c.stderr),
        ("stdout", &stdout, &c.stdout),
    ] {
        if let Some(n) = needles.iter().find(|n| !text.contains(&expand(n, dir))) {
            return Some(format!("{stream} lacks `{n}`: {text}"));
        }
    }
    if !c.succeeds && snapshot(dir) != before {
        return Some(format!(
            "failed but changed its directory; stderr: {stderr}"
        ));
    }
    None
}

#[test]
fn every_command_case_has_its_outcome() {
    let text = std::fs::read_to_string(Path::new(REPO).join("tests/corpus/commands.toml")).unwrap();
    let corpus: Corpus = toml::from_str(&text).unwrap();
    assert!(corpus.case.len() >= 60, "{} cases", corpus.case.len());
    let root = std::env::temp_dir().join(format!("talus-commands-{}", std::process::id()));
    let wrong: Vec<String> = corpus
        .case
        .iter()
        .enumerate()
        .filter_map(|(k, c)| {
            run_case(c, &root.join(k.to_string())).map(|w| format!("case {k} ({}): {w}", c.what))
        })
        .collect();
    std::fs::remove_dir_all(&root).ok();
    assert!(
        wrong.is_empty(),
        "{} of {}:\n{}",
        wrong.len(),
        corpus.case.len(),
        wrong.join("\n\n")
    );
}
