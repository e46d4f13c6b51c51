//! A sweep over MPI ranks (`mpirun -n 2 talus run`, cargo feature `mpi`): its summary equals
//! the one-process summary case by case, a case that fails on a rank is reported by rank 0
//! with a non-zero exit, and `talus resume` under mpirun continues each case from its own
//! checkpoint. Needs `mpirun` on PATH (Debian: openmpi-bin); run with
//! `cargo test --release --features mpi --test mpi`.
#![cfg(feature = "mpi")]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
mod common;
use common::{TINY, talus};

/// Three cases on two ranks: rank 0 runs cases 0 and 2, rank 1 case 1.
fn sweep() -> String {
    format!("{TINY}[sweep]\ncore_radius = [0.0, 0.4, 0.7]\n")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("talus-mpi-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `talus ARGS` on `ranks` MPI ranks: (exit code, stdout, stderr).
fn on_ranks(ranks: usize, args: &[&str]) -> (i32, String, String) {
    let out = Command::new("mpirun")
        .args(["-n", &ranks.to_string(), "--oversubscribe"])
        .arg(env!("CARGO_BIN_EXE_talus"))
        .args(args)
        // the CI runs as root, which Open MPI refuses unless told
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("run mpirun");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn have_mpirun() -> bool {
    let found = Command::new("mpirun").arg("--version").output().is_ok();
    if !found {
        eprintln!("mpirun not found (Debian: openmpi-bin): the MPI sweep is not tested");
    }
    found
}

/// The summary's runs, without what depends on the machine's speed.
fn runs(dir: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let summary: Value = serde_json::from_str(&text).unwrap();
    let mut runs = summary["runs"].as_array().unwrap().clone();
    for r in &mut runs {
        let r = r.as_object_mut().unwrap();
        r.remove("wall_seconds");
        r.remove("timing");
    }
    runs
}

fn ranks_of(dir: &Path) -> u64 {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str::<Value>(&text).unwrap()["ranks"]
        .as_u64()
        .unwrap()
}

/// A scratch directory with the sweep's config, and the sweep run there on one process into
/// `one/`: (directory, config, the one-process output).
fn one_process_sweep(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let d = scratch(name);
    let cfg = d.join("sweep.toml");
    std::fs::write(&cfg, sweep()).unwrap();
    let one = d.join("one");
    let (code, _, err) = talus(&["run", cfg.to_str().unwrap(), "--out", one.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    (d, cfg, one)
}

/// Both summaries hold the same three runs, case by case (wall times aside).
fn assert_same_runs(a: &Path, b: &Path, what: &str) {
    let (x, y) = (runs(a), runs(b));
    assert_eq!(x.len(), 3);
    assert_eq!(x.len(), y.len(), "{what}: a different number of cases");
    for (k, (r, s)) in x.iter().zip(&y).enumerate() {
        assert_eq!(r, s, "case {k} differs: {what}");
    }
}

#[test]
fn a_sweep_over_two_ranks_equals_one_process_case_by_case() {
    if !have_mpirun() {
        return;
    }
    let (d, cfg, one) = one_process_sweep("equal");
    let two = d.join("two");
    let (code, stdout, err) = on_ranks(
        2,
        &["run", cfg.to_str().unwrap(), "--out", two.to_str().unwrap()],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        stdout.matches("peak spin").count(),
        3,
        "rank 0 alone reports, every case once: {stdout}"
    );
    assert_same_runs(&one, &two, "one process against two ranks");
    assert_eq!((ranks_of(&one), ranks_of(&two)), (1, 2));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_halted_rank_is_reported_and_resume_continues_each_case() {
    if !have_mpirun() {
        return;
    }
    let (d, cfg, whole) = one_process_sweep("resume");
    let halted = d.join("halted");
    let (code, _, err) = on_ranks(
        2,
        &[
            "run",
            cfg.to_str().unwrap(),
            "--out",
            halted.to_str().unwrap(),
            "--set",
            "output.halt_after_steps=700",
        ],
    );
    assert_ne!(code, 0, "a halted sweep must fail: {err}");
    assert!(
        err.contains("run 1 failed: (on rank 1)") && err.contains("halted after 700 steps"),
        "rank 0 must report rank 1's case: {err}"
    );
    for k in 0..3 {
        assert!(
            halted.join(format!("run_{k}/checkpoint.json")).exists(),
            "case {k}"
        );
    }
    let stored = halted.join("config.toml");
    let text = std::fs::read_to_string(&stored)
        .unwrap()
        .replace("halt_after_steps = 700", "");
    std::fs::write(&stored, text).unwrap();
    let (code, _, err) = on_ranks(2, &["resume", halted.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_same_runs(&whole, &halted, "the resumed sweep against the whole one");
    std::fs::remove_dir_all(&d).unwrap();
}
