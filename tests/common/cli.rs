//! The `trajred` binary and scratch folders for its outputs.

use std::path::PathBuf;
use std::process::Command;

/// Path of the `trajred` binary Cargo built for the tests.
pub const BIN: &str = env!("CARGO_BIN_EXE_trajred");

/// A command running the `trajred` binary.
pub fn bin() -> Command {
    Command::new(BIN)
}

/// A fresh, empty folder `name` for one test's files, under Cargo's scratch folder for
/// integration tests, named after the calling test file (`tests/route.rs` and
/// `name` = `blocked` give `route-blocked`), so two files never share a folder.
#[track_caller]
pub fn scratch(name: &str) -> PathBuf {
    let caller = std::path::Path::new(std::panic::Location::caller().file());
    let file = caller
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("tests");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{file}-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}
