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
/// integration tests and the test file's module path (each file of `tests/` has its own
/// copy of this module, so two files never share a folder).
pub fn scratch(name: &str) -> PathBuf {
    let module = module_path!().replace("::", "-");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{module}-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}
