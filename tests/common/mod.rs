//! Helpers shared by the integration tests.

use std::process::Command;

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
