//! Helpers shared by the integration tests.

use std::process::Command;

#[allow(dead_code)] // each test crate compiles this module; not all use every helper
/// A spin-up experiment of 80 grains that runs in seconds: one case, direct gravity, the
/// checkpoint interval out of reach (the tests of runs, resumes and MPI sweeps).
pub const TINY: &str = r#"
name = "tiny"
[aggregate]
particles = 80
seed = 3
overlap_target = 0.01
compaction_time = 3.0
settle_time = 4.0
[spinup]
model = "step-increments"
initial_spin = 0.6
ramp_increment = 0.2
increment = 0.05
hold = 0.5
stop_after_peak = 1.0
max_spin = 0.9
[gravity]
model = "direct"
refresh_every = 2
[layout]
model = "core-shell"
core_radius = 0.5
[output]
series_every = 0.1
checkpoint_seconds = 1.0e9
"#;

/// Run the `talus` binary: (exit code, stdout, stderr).
pub fn talus(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(args)
        .output()
        .expect("run talus");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[allow(dead_code)] // each test crate compiles this module; not all use every helper
/// Run `talus` expecting a clear failure: non-zero exit, no panic, and every needle in stderr.
pub fn assert_fails_with(args: &[&str], needles: &[&str]) {
    let (code, _, err) = talus(args);
    assert_ne!(code, 0, "{args:?} should fail");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{err}` lacks `{n}`");
    }
}
