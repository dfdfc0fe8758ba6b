//! Writers for the run's outputs, one per format: CSV rows, `summary.json`, the console
//! table and the SVG figure, the sweep's CSV and map ([`sweep`]), the fuzz's CSV
//! and table ([`fuzz`], [`fuzz_moving`]), the benchmark's table and JSON ([`mod@bench`]) and the
//! comparison's table and CSV ([`compare`], [`compare_redundancy`]). Each turns
//! [`crate::run::Episode`]s (or sweep runs) into text; writing files (atomically,
//! through a temporary name) is [`write_atomic`]'s job. The writers of the
//! `trajred dynamics` report are in [`dynamics`]. Beside each run's CSV go its
//! time-series figure ([`series`]) and its viewer page ([`html`]): [`viewer_files`].
//! Every SVG writer draws through [`plot`].

pub mod bench;
pub mod chain;
pub mod chain_limits;
pub mod chain_moving;
pub mod chain_view;
pub mod compare;
pub mod compare_redundancy;
pub mod csv;
pub mod dynamics;
pub mod fuzz;
pub mod fuzz_chain;
pub mod fuzz_chain_limits;
pub mod fuzz_chain_moving;
pub mod fuzz_limits;
pub mod fuzz_moving;
pub mod html;
pub mod json;
pub mod plot;
pub mod series;
pub mod svg;
pub mod sweep;
pub mod table;
pub mod trials;

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary file in the same folder, renamed into
/// place once complete, so a failed run never leaves a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The files that go beside a run's CSV `csv`: `NAME_series.svg` (the run against
/// time) and `NAME.html` (the page that animates it), as (file name, text).
pub fn viewer_files(episode: &crate::run::Episode, csv: &str) -> [(String, String); 2] {
    viewer_files_with_trials(episode, csv, None)
}

/// [`viewer_files`] of a run's last trial, the page showing the error against the
/// trial when `trials` has more than one ([`html::page_with_trials`]).
pub fn viewer_files_with_trials(
    episode: &crate::run::Episode,
    csv: &str,
    trials: Option<&[crate::run::TrialRow]>,
) -> [(String, String); 2] {
    let name = &episode.scenario.name;
    [
        (format!("{name}_series.svg"), series::figure(episode)),
        (
            format!("{name}.html"),
            html::page_with_trials(episode, csv, trials),
        ),
    ]
}

/// The text of a CSV file written by `rows` into a [`::csv::Writer`] made by `builder`
/// (records end with `\n`).
///
/// # Panics
/// If a row has a field count other than the header's: a bug of the writer, caught by
/// the tests, never by input.
pub(crate) fn csv_text(
    builder: &mut ::csv::WriterBuilder,
    rows: impl FnOnce(&mut ::csv::Writer<Vec<u8>>) -> ::csv::Result<()>,
) -> String {
    let mut w = builder
        .terminator(::csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    let bytes = rows(&mut w)
        .map_err(|e| e.to_string())
        .and_then(|()| w.into_inner().map_err(|e| e.to_string()))
        .expect("every CSV row has the header's fields, and memory takes every write");
    String::from_utf8(bytes).expect("CSV fields are UTF-8 strings")
}

/// Formats a float for CSV and JSON: shortest round-trip decimal; non-finite as `null`
/// in JSON (see [`json`]) and as `inf`/`nan` spelled out in CSV.
pub(crate) fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else if x.is_nan() {
        "nan".into()
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}
