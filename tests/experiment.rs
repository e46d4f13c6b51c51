//! The experiment runner: config validation, bit-identical resume after an interruption, and
//! the physics of a tiny spin-up (porosity, rigid increments, outputs).

use std::path::{Path, PathBuf};
mod common;
use common::{TINY, talus};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("talus-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_config(dir: &Path, text: &str) -> String {
    let p = dir.join("tiny.toml");
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// Remove what depends on the machine's speed: the wall time and its breakdown by stage.
fn strip_wall(v: &mut serde_json::Value) {
    v.as_object_mut().unwrap().remove("wall_seconds");
    v.as_object_mut().unwrap().remove("timing");
}

#[test]
fn interrupted_run_resumes_bit_identically() {
    let a = scratch("a");
    let cfg = write_config(&a, TINY);
    let (code, _, err) = talus(&["run", &cfg, "--out", a.join("out").to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");

    let b = scratch("b");
    let cfg_b = write_config(&b, TINY);
    let out_b = b.join("out");
    let (code, _, err) = talus(&[
        "run",
        &cfg_b,
        "--out",
        out_b.to_str().unwrap(),
        "--set",
        "output.halt_after_steps=700",
    ]);
    assert_eq!(code, 1, "the halted run must fail: {err}");
    assert!(err.contains("halted after 700 steps"), "{err}");
    assert!(out_b.join("run_0/checkpoint.json").exists());
    // the resumed run must not halt again: clear the option in the stored config
    let stored = out_b.join("config.toml");
    let text = std::fs::read_to_string(&stored)
        .unwrap()
        .replace("halt_after_steps = 700", "");
    std::fs::write(&stored, text).unwrap();
    let (code, _, err) = talus(&["resume", out_b.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        !out_b.join("run_0/checkpoint.json").exists(),
        "checkpoint removed at the end"
    );

    let series_a = std::fs::read_to_string(a.join("out/run_0/series.csv")).unwrap();
    let series_b = std::fs::read_to_string(out_b.join("run_0/series.csv")).unwrap();
    assert!(series_a.lines().count() > 20);
    let first_diff = series_a
        .lines()
        .zip(series_b.lines())
        .position(|(x, y)| x != y);
    assert!(
        first_diff.is_none(),
        "series differ after resume from row {first_diff:?}"
    );
    assert_eq!(series_a.lines().count(), series_b.lines().count());
    let mut ra: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("out/run_0/result.json")).unwrap())
            .unwrap();
    let mut rb: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_b.join("run_0/result.json")).unwrap())
            .unwrap();
    strip_wall(&mut ra);
    strip_wall(&mut rb);
    assert_eq!(ra, rb);
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// The result of run 0 of an output directory, without its wall times.
fn result_of(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("run_0/result.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    strip_wall(&mut v);
    v
}

/// A case killed before its first checkpoint (only the aggregate written) resumes to the
/// uninterrupted result bit for bit: the packing keeps every grain's mass as written.
/// A checkpoint that is damaged, of another run, or that vouches for series rows that are
/// gone is refused with the file named, never a panic or a silent loss.
#[test]
fn resume_is_exact_before_the_first_checkpoint_and_bad_checkpoints_are_refused() {
    let d = scratch("ckpt");
    let cfg = write_config(&d, TINY);
    let whole = d.join("whole");
    let (code, _, err) = talus(&["run", &cfg, "--out", whole.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    // killed as soon as the aggregate existed: no run directory, no summary
    let early = d.join("early");
    let (code, _, err) = talus(&["run", &cfg, "--out", early.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    std::fs::remove_dir_all(early.join("run_0")).unwrap();
    std::fs::remove_file(early.join("summary.json")).unwrap();
    let (code, _, err) = talus(&["resume", early.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(result_of(&whole), result_of(&early));

    // a halted run leaves a checkpoint; damage it in three ways
    let halted = d.join("halted");
    halted_run(&cfg, &halted, &[]);
    let ckpt = halted.join("run_0/checkpoint.json");
    let series = halted.join("run_0/series.csv");
    let (good_ckpt, good_series) = (
        std::fs::read_to_string(&ckpt).unwrap(),
        std::fs::read_to_string(&series).unwrap(),
    );
    let (head, body) = good_ckpt.split_once('\n').unwrap();
    let digit = body.find(|c: char| c.is_ascii_digit() && c != '9').unwrap();
    let mut edited = body.to_string();
    let next = (edited.as_bytes()[digit] + 1) as char;
    edited.replace_range(digit..digit + 1, &next.to_string());
    let damaged = [
        (format!("{head}\n{edited}"), good_series.clone(), "checksum"),
        (
            good_ckpt.replacen("\"grains\":80", "\"grains\":120", 1),
            good_series.clone(),
            "120 grains",
        ),
        (
            good_ckpt.clone(),
            good_series.lines().next().unwrap().to_string() + "\n",
            "rows were lost",
        ),
    ];
    for (c, s, says) in damaged {
        std::fs::write(&ckpt, c).unwrap();
        std::fs::write(&series, s).unwrap();
        let (code, _, err) = talus(&["resume", halted.to_str().unwrap()]);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(says) && err.contains("run_0"),
            "`{says}` not in: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    std::fs::write(&ckpt, good_ckpt).unwrap();
    std::fs::write(&series, good_series).unwrap();
    let (code, _, err) = talus(&["resume", halted.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(result_of(&whole), result_of(&halted));
    let _ = std::fs::remove_dir_all(&d);
}

/// A run halted with a checkpoint, its stored config cleared of the halt.
fn halted_run(cfg: &str, out: &Path, sets: &[&str]) {
    let mut args = vec!["run", cfg, "--out", out.to_str().unwrap()];
    args.extend(["--set", "output.halt_after_steps=700"]);
    for s in sets {
        args.extend(["--set", s]);
    }
    let (code, _, err) = talus(&args);
    assert_eq!(code, 1, "{err}");
    let stored = out.join("config.toml");
    let text = std::fs::read_to_string(&stored).unwrap();
    std::fs::write(&stored, text.replace("halt_after_steps = 700", "")).unwrap();
}

/// `resume` refuses what does not continue the run that wrote the checkpoint: an edited
/// `config.toml` (the spin limit, a region's cohesion, the grain count) and a checkpoint of
/// another experiment of the same size, each naming the checkpoint and leaving every file but
/// the summary's record of the case's error as it was; then, with the directory as a kill in the middle of a checkpoint write leaves it
/// (the last good checkpoint and a partial `.checkpoint.json.tmpPID` beside it), resume
/// removes the temporary and ends bit for bit as the uninterrupted run.
#[test]
fn resume_refuses_edits_and_foreign_checkpoints_and_survives_a_torn_write() {
    let d = scratch("bind");
    let cfg = write_config(&d, TINY);
    let whole = d.join("whole");
    let (code, _, err) = talus(&["run", &cfg, "--out", whole.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (mine, other) = (d.join("mine"), d.join("other"));
    halted_run(&cfg, &mine, &[]);
    halted_run(&cfg, &other, &["aggregate.seed=4"]);
    let stored = mine.join("config.toml");
    let good = std::fs::read_to_string(&stored).unwrap();
    let edits = [
        ("max_spin = 0.9", "max_spin = 0.95"),
        ("particles = 80", "particles = 81"),
        ("[layout]", "[layout]\ncore = { cohesion = 0.3 }"),
    ];
    let ckpt = mine.join("run_0/checkpoint.json");
    let sorted = |d: &Path| {
        let mut v = files_under(d);
        v.sort();
        v
    };
    let files_before = sorted(&mine);
    let bytes_before: Vec<Vec<u8>> = files_before
        .iter()
        .map(|f| std::fs::read(f).unwrap())
        .collect();
    let refused = |why: &str| {
        let (code, _, err) = talus(&["resume", mine.to_str().unwrap()]);
        assert_ne!(code, 0, "{why}: resumed: {err}");
        assert!(!err.contains("panicked"), "{why}: {err}");
        assert!(
            err.contains("config.toml") || err.contains("checkpoint.json"),
            "{why}: {err}"
        );
        err
    };
    for (from, to) in edits {
        assert!(good.contains(from), "{from}");
        std::fs::write(&stored, good.replacen(from, to, 1)).unwrap();
        let err = refused(to);
        if !to.starts_with("particles") {
            assert!(
                err.contains("another config, case or packing"),
                "{to}: {err}"
            );
        }
        std::fs::write(&stored, &good).unwrap();
    }
    let own = std::fs::read(&ckpt).unwrap();
    std::fs::copy(other.join("run_0/checkpoint.json"), &ckpt).unwrap();
    let err = refused("a foreign checkpoint");
    assert!(err.contains("checkpoint.json"), "{err}");
    std::fs::write(&ckpt, &own).unwrap();
    let bytes_after: Vec<Vec<u8>> = files_before
        .iter()
        .map(|f| std::fs::read(f).unwrap())
        .collect();
    assert_eq!(
        sorted(&mine),
        files_before,
        "refusals added or removed files"
    );
    let changed: Vec<&PathBuf> = files_before
        .iter()
        .zip(bytes_before.iter().zip(&bytes_after))
        .filter(|(_, (a, b))| a != b)
        .map(|(f, _)| f)
        .filter(|f| !f.ends_with("summary.json"))
        .collect();
    // summary.json records each case's last error (now the refusal); nothing else moves
    assert!(changed.is_empty(), "refusals changed {changed:?}");

    // a kill in the middle of the next checkpoint's write
    let torn = mine.join("run_0/.checkpoint.json.tmp4000000");
    std::fs::write(&torn, &own[..own.len() / 2]).unwrap();
    let (code, _, err) = talus(&["resume", mine.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(!torn.exists(), "the torn temporary is left behind");
    assert_eq!(result_of(&whole), result_of(&mine));
    assert_eq!(
        std::fs::read_to_string(whole.join("run_0/series.csv")).unwrap(),
        std::fs::read_to_string(mine.join("run_0/series.csv")).unwrap()
    );
    // a finished run without its displacement.csv: resume refuses naming the file, replot
    // (of a results directory kept lean) says which slices it did not redraw
    std::fs::remove_file(mine.join("run_0/displacement.csv")).unwrap();
    let (code, _, err) = talus(&["resume", mine.to_str().unwrap()]);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("run_0/displacement.csv: missing"), "{err}");
    let (code, out, err) = talus(&["replot", mine.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("not redrawn (no displacement.csv): run_0"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A spin-up driven far past failure (a ramp to Ω = 3, three times the bounds) disrupts the
/// body: the run ends with a physical stop and a result, not a numerical blow-up, and a
/// garbage `displacement.csv` is refused by replot naming the file and line.
#[test]
fn a_spin_up_past_failure_is_a_disruption_not_a_blow_up() {
    let d = scratch("disrupt");
    let cfg = write_config(&d, TINY);
    let out = d.join("out");
    let (code, _, err) = talus(&[
        "run",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "spinup.initial_spin=3.0",
        "--set",
        "spinup.max_spin=3.5",
        "--set",
        "spinup.stop_after_peak=5.0",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("blow-up"), "{err}");
    let r = result_of(&out);
    let shed = r["lofted"].as_u64().unwrap() + r["escaped"].as_u64().unwrap();
    assert!(shed >= 10, "{shed} grains shed: {r}");
    assert!(r["peak_spin"].as_f64().unwrap() < 2.0, "{r}");
    std::fs::write(out.join("run_0/displacement.csv"), "x,y\n1,2,3\n").unwrap();
    let (code, _, err) = talus(&["replot", out.to_str().unwrap()]);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("displacement.csv"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// `kill -9` at three moments of a case's spin-up (checkpoints every 0.2 s of wall time, so
/// the kill finds one of any age, and series rows beyond it), then `talus resume`: every
/// resumed case ends bit for bit as the uninterrupted one (series and result).
#[test]
fn resume_after_a_kill_at_any_moment_is_exact() {
    let d = scratch("kill");
    let cfg = write_config(&d, TINY);
    // a longer hold per increment: a spin-up of several seconds to kill into
    let set = [
        "--set",
        "output.checkpoint_seconds=0.2",
        "--set",
        "spinup.hold=2.0",
        "--set",
        "spinup.stop_after_peak=3.0",
    ];
    let run = |out: &Path| {
        let child = std::process::Command::new(env!("CARGO_BIN_EXE_talus"))
            .args([&["run", &cfg, "--out", out.to_str().unwrap()][..], &set[..]].concat())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        while !out.join("run_0/series.csv").exists() {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        child
    };
    // the uninterrupted case, and how long its spin-up takes (from its series file to its
    // result)
    let whole = d.join("whole");
    let mut child = run(&whole);
    let started = std::time::Instant::now();
    while !whole.join("run_0/result.json").exists() {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let spin_up = started.elapsed();
    assert!(child.wait().unwrap().success());
    let series_whole = std::fs::read_to_string(whole.join("run_0/series.csv")).unwrap();
    for (k, fraction) in [0.1, 0.35, 0.6].into_iter().enumerate() {
        let out = d.join(format!("killed{k}"));
        let mut child = run(&out);
        std::thread::sleep(spin_up.mul_f64(fraction));
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(
            !out.join("run_0/result.json").exists(),
            "the case finished before the kill at {fraction}"
        );
        let (code, _, err) = talus(&["resume", out.to_str().unwrap()]);
        assert_eq!(code, 0, "kill at {fraction} of the spin-up: {err}");
        let series = std::fs::read_to_string(out.join("run_0/series.csv")).unwrap();
        assert!(series == series_whole, "kill at {fraction}: series differ");
        assert_eq!(result_of(&whole), result_of(&out), "kill at {fraction}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// An output directory holding someone else's files, or locked by a live run, is refused
/// before anything is written.
#[test]
fn output_directories_are_not_mixed_or_shared() {
    let d = scratch("outdir");
    let cfg = write_config(&d, TINY);
    let foreign = d.join("foreign");
    std::fs::create_dir_all(foreign.join("run_0")).unwrap();
    std::fs::write(foreign.join("summary.json"), "{}").unwrap();
    let (code, _, err) = talus(&["run", &cfg, "--out", foreign.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("already holds files"), "{err}");
    assert_eq!(
        std::fs::read_to_string(foreign.join("summary.json")).unwrap(),
        "{}"
    );
    let locked = d.join("locked");
    std::fs::create_dir_all(&locked).unwrap();
    // held by this (live) test process
    std::fs::write(locked.join(".talus.lock"), std::process::id().to_string()).unwrap();
    let (code, _, err) = talus(&["run", &cfg, "--out", locked.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("in use by another talus process"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// The stage timers of a run: one force evaluation per step (and the first), gravity every
/// second step as configured, every stage non-negative and their sum within the wall time;
/// the run's report prints the shares.
fn check_stage_timing(run: &serde_json::Value, stdout: &str) {
    let t = &run["timing"];
    let e = &t["engine"];
    let steps = run["steps"].as_u64().unwrap();
    let evaluations = e["evaluations"].as_u64().unwrap();
    assert!(
        (steps..=steps + 2).contains(&evaluations),
        "{evaluations} evaluations, {steps} steps"
    );
    let fields = e["field_evaluations"].as_u64().unwrap();
    assert!(
        fields.abs_diff(steps / 2) <= 2,
        "{fields} field evaluations in {steps} steps"
    );
    assert!(e["list_build_count"].as_u64().unwrap() >= 1);
    let seconds = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    let parts = ["list_builds", "fields", "contacts", "gather", "drift"]
        .iter()
        .map(|k| seconds(e, k))
        .chain(["measurements", "output"].iter().map(|k| seconds(t, k)))
        .collect::<Vec<_>>();
    assert!(parts.iter().all(|&p| p >= 0.0), "{t}");
    let total = seconds(t, "total");
    assert!(
        parts.iter().sum::<f64>() <= total * 1.01 + 1e-3,
        "stages exceed the total: {t}"
    );
    assert!(stdout.contains("time by stage: list builds"), "{stdout}");
}

#[test]
fn tiny_spin_up_produces_every_output_and_sane_physics() {
    let d = scratch("phys");
    let cfg = write_config(&d, TINY);
    let out = d.join("out");
    let (code, stdout, err) = talus(&["run", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let run = &s["runs"][0];
    check_stage_timing(run, &stdout);
    for k in [
        "core_radius",
        "shell_cohesion",
        "core_cohesion",
        "particles",
        "porosity",
        "peak_spin",
        "peak_time",
        "lofted",
        "escaped",
        "wall_seconds",
    ] {
        assert!(!run[k].is_null(), "summary lacks {k}: {run}");
    }
    assert!(
        run["analytic"]["shell_lower_bound_spin"].is_number()
            && run["analytic"]["shell_upper_bound_spin"].is_number()
    );
    // a random loose packing of frictionless spheres compacted by gravity
    let porosity = run["porosity"].as_f64().unwrap();
    assert!((0.25..0.48).contains(&porosity), "porosity {porosity}");
    // the ramp and increments are rigid rotations: the measured spin follows the schedule
    // while the body is far below failure (0.9 < every bound here)
    let peak = run["peak_spin"].as_f64().unwrap();
    assert!((peak - 0.9).abs() < 0.03, "peak {peak}");
    for f in [
        "run_0/series.csv",
        "run_0/result.json",
        "run_0/start.vtu",
        "run_0/end.vtu",
        "run_0/displacement.csv",
        "spin_vs_time.png",
        "spin_vs_time.svg",
        "peaks_vs_bounds.png",
        "run_0/displacement_slices.png",
        "aggregate.json",
        "packing.csv",
        "config.toml",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let vtu = std::fs::read_to_string(out.join("run_0/end.vtu")).unwrap();
    for name in ["radius", "region", "latitude", "displacement"] {
        assert!(
            vtu.contains(&format!("Name=\"{name}\"")),
            "VTU lacks {name}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn check_validates_presets_and_rejects_bad_configs() {
    for preset in [
        "examples/paper/quick.toml",
        "examples/paper/quick-calibrated.toml",
        "examples/paper/quick-calibrated-repulsive.toml",
        "examples/paper/quick-repulsive.toml",
        "examples/paper/hirabayashi2015.toml",
    ] {
        let p = format!("{}/{preset}", env!("CARGO_MANIFEST_DIR"));
        let (code, out, err) = talus(&["check", &p]);
        assert_eq!(code, 0, "{preset}: {err}");
        assert!(out.contains("valid") && out.contains("time step"), "{out}");
    }
    let d = scratch("bad");
    let cases = [
        (
            TINY.replace("particles = 80", "particles = 80\nparticle = 3"),
            vec!["aggregate", "particle"],
        ),
        (
            TINY.replace(
                "[spinup]\nmodel = \"step-increments\"",
                "[spinup]\nmodel = \"ramp\"",
            ),
            vec!["spinup.model", "\"step-increments\""],
        ),
        (
            TINY.replace("hold = 0.5", "hold = -0.5"),
            vec!["spinup.hold", "-0.5"],
        ),
        (
            TINY.replace("core_radius = 0.5", "core_radius = 1.5"),
            vec!["layout.core_radius", "[0, 1)"],
        ),
        (
            TINY.replace("name = \"tiny\"", "name = \"tiny\"\nspeed = 3"),
            vec!["speed", "\"aggregate\""],
        ),
    ];
    for (text, needles) in cases {
        let p = write_config(&d, &text);
        let (code, _, err) = talus(&["check", &p]);
        assert_eq!(code, 2, "{text}");
        assert!(!err.contains("panicked"));
        for n in needles {
            assert!(err.contains(n), "`{err}` lacks `{n}`");
        }
    }
    let p = write_config(&d, TINY);
    // a directory holding another experiment is not silently reused
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("config.toml"), "name = \"other\"\n").unwrap();
    let (code, _, err) = talus(&["run", &p, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("different config") && err.contains("talus resume"),
        "{err}"
    );
    let (code, _, err) = talus(&["check", &p, "--set", "aggregate.overlap_target=-1"]);
    assert_eq!(code, 2);
    assert!(err.contains("aggregate.overlap_target"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Every file under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// A full disk, three times over: a file-size limit (`ulimit -f`, with SIGXFSZ ignored, so
/// that writes past it fail as on a full disk) stops the run at the packing, at the series
/// and at the plots. Each time: a non-zero exit naming the file, no temporary file left, no
/// truncated JSON, the failed case recorded; and `talus resume` with room again ends exactly
/// as the uninterrupted run.
#[test]
fn a_full_disk_stops_cleanly_and_resume_completes_exactly() {
    let d = scratch("full");
    let cfg = write_config(&d, TINY);
    let whole = d.join("whole");
    let (code, _, err) = talus(&["run", &cfg, "--out", whole.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let series_whole = std::fs::read_to_string(whole.join("run_0/series.csv")).unwrap();
    for kb in [4, 16, 40] {
        let out = d.join(format!("limit{kb}"));
        let script = format!("trap '' XFSZ; ulimit -f {kb}; exec \"$0\" run \"$1\" --out \"$2\"",);
        let o = std::process::Command::new("bash")
            .args(["-c", &script, env!("CARGO_BIN_EXE_talus"), &cfg])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "limit {kb} KB: {err}");
        assert!(
            err.contains("File too large") && err.contains(out.to_str().unwrap()),
            "limit {kb} KB: the error names the file: {err}"
        );
        for f in files_under(&out) {
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            assert!(!name.contains(".tmp"), "limit {kb} KB: {name} left behind");
            if name.ends_with(".json") {
                let text = std::fs::read_to_string(&f).unwrap();
                let v: serde_json::Value = serde_json::from_str(&text)
                    .unwrap_or_else(|e| panic!("limit {kb} KB: {name} truncated: {e}"));
                if name == "summary.json" && err.contains("run 0 failed") {
                    assert!(
                        v["failed"][0]["error"]
                            .as_str()
                            .unwrap()
                            .contains("File too large")
                    );
                }
            }
        }
        let (code, _, err) = talus(&["resume", out.to_str().unwrap()]);
        assert_eq!(code, 0, "limit {kb} KB, resumed: {err}");
        let series = std::fs::read_to_string(out.join("run_0/series.csv")).unwrap();
        assert!(
            series == series_whole,
            "limit {kb} KB: series differ after resume"
        );
        assert_eq!(result_of(&whole), result_of(&out), "limit {kb} KB");
    }
    let _ = std::fs::remove_dir_all(&d);
}
