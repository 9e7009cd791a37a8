//! The command-line tool on a pipe that closes before it has written everything.

use std::process::{Command, Stdio};

/// `dancegraph analyze-music FILE --json | head -1`: the reader is gone before the JSON is
/// written; the tool stops quietly (SIGPIPE) instead of panicking on the broken pipe.
#[test]
fn a_closed_pipe_stops_the_tool_without_a_panic() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_dancegraph"))
        .args(["analyze-music", "--json"])
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/race1-jt_0-30s.ogg"
        ))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_ne!(out.status.code(), Some(101), "{stderr}");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(
            out.status.signal(),
            Some(libc::SIGPIPE),
            "{:?} {stderr}",
            out.status
        );
    }
}
