//! Bad input gets a clear answer and loses nothing: every malformed scenario file in
//! `tests/bad_input/` makes `trajred run` exit with status 2 and print one line that
//! names the file, the key and what is allowed, and no output file is written. The
//! expected key and phrase of each file are listed in `tests/bad_input/expected.txt`.

use std::path::{Path, PathBuf};

use crate::common;
use common::{bin, scratch};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_input")
}

/// `(file, key, phrase)` for every line of the manifest.
fn expected() -> Vec<(String, String, String)> {
    let text = std::fs::read_to_string(dir().join("expected.txt")).expect("manifest");
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let parts: Vec<&str> = l.split('|').map(str::trim).collect();
            assert_eq!(parts.len(), 3, "manifest line `{l}`");
            (parts[0].into(), parts[1].into(), parts[2].into())
        })
        .collect()
}

#[test]
fn manifest_lists_every_file_and_at_least_fifteen() {
    let mut on_disk: Vec<String> = std::fs::read_dir(dir())
        .expect("bad_input folder")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = expected().into_iter().map(|(f, _, _)| f).collect();
    listed.sort();
    assert_eq!(on_disk, listed);
    assert!(listed.len() >= 15, "{} files", listed.len());
}

#[test]
fn every_bad_file_exits_2_with_one_line_and_writes_nothing() {
    for (file, key, phrase) in expected() {
        let out = scratch(&file);
        let missing = out.join("never-created");
        for target in [&out, &missing] {
            let o = bin()
                .current_dir(dir())
                .args(["run", &file, "--out"])
                .arg(target)
                .output()
                .expect("run trajred");
            let stderr = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{file}: {stderr}");
            assert!(o.stdout.is_empty(), "{file}: wrote to stdout");
            let lines: Vec<&str> = stderr.lines().collect();
            assert_eq!(lines.len(), 1, "{file}: {stderr}");
            let line = lines[0];
            assert!(line.contains(&file), "{file}: file not named in `{line}`");
            if key != "-" {
                assert!(
                    line.contains(&format!(": {key}: ")),
                    "{file}: key `{key}` not named in `{line}`"
                );
            }
            assert!(line.contains(&phrase), "{file}: `{phrase}` not in `{line}`");
        }
        let left: Vec<_> = std::fs::read_dir(&out).expect("scratch").collect();
        assert!(left.is_empty(), "{file}: left {} file(s)", left.len());
        assert!(!missing.exists(), "{file}: created the output folder");
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn a_bad_file_among_good_ones_stops_the_whole_run_before_anything_is_written() {
    let out = scratch("mixed");
    let good = out.join("good.toml");
    std::fs::write(&good, "[target]\noffset_m = [0.25, 0.0]\n").expect("write");
    let o = bin()
        .args(["run"])
        .arg(&good)
        .arg(dir().join("negative_radius.toml"))
        .arg("--out")
        .arg(out.join("o"))
        .output()
        .expect("run trajred");
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.join("o").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_sweep_flags_exit_2_with_the_flag_named() {
    for (args, flag) in [
        (&["--radius", "-0.05"][..], "--radius"),
        (&["--radius", "abc"][..], "--radius"),
        (&["--grid", "0x5"][..], "--grid"),
        (&["--grid", "9by5"][..], "--grid"),
        (&["--threads", "0"][..], "--threads"),
        (&["--hold", "0.0005"][..], "--hold"),
        (&["--mass-scale", "0"][..], "--mass-scale"),
        (&["--q-noise", "-1"][..], "--q-noise"),
        (&["--frobnicate"][..], "--frobnicate"),
    ] {
        let out = scratch("flags");
        let o = bin()
            .arg("sweep")
            .args(args)
            .arg("--out")
            .arg(out.join("o"))
            .output()
            .expect("run trajred");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(flag), "{args:?}: {stderr}");
        assert!(!out.join("o").exists());
        let _ = std::fs::remove_dir_all(&out);
    }
}
