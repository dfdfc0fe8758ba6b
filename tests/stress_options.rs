//! The pieces the binary and the Python binding share (issue 16): the stress options'
//! mapping to overrides, the sweep's hold rule and the words for an unreadable file.

use crate::common;

use trajred::report::sweep::{
    Overrides, StressKind, StressValue, SweepSettings, PAPER_HOLD_S, STRESS_OPTIONS,
};
use trajred::scenario::Scenario;

/// Every option sets its field with a value of its kind and refuses the other kind;
/// an unknown name sets nothing.
#[test]
fn every_stress_option_sets_its_override() {
    for (name, kind) in STRESS_OPTIONS {
        let (right, wrong) = match kind {
            StressKind::Flag => (StressValue::Flag(true), StressValue::Number(Some(0.5))),
            StressKind::Number => (StressValue::Number(Some(0.5)), StressValue::Flag(true)),
        };
        let mut o = Overrides::default();
        assert!(!o.set(name, wrong), "{name}");
        assert_eq!(o, Overrides::default(), "{name}");
        assert!(o.set(name, right), "{name}");
        assert_ne!(o, Overrides::default(), "{name} set nothing");
    }
    let mut o = Overrides::default();
    assert!(!o.set("mass-scale", StressValue::Number(Some(0.8))));
    assert!(o.set("no_filter", StressValue::Flag(true)));
    assert_eq!(o.filter, Some(false));
    assert!(o.set("no_filter", StressValue::Flag(false)));
    assert_eq!(o.filter, None, "no_filter off keeps the scenario's filter");
}

/// The sweep's hold: the override's (taken out of the overrides), else the paper's,
/// else the default.
#[test]
fn the_sweep_hold_rule() {
    let default = SweepSettings::default().hold;
    let mut s = SweepSettings::default();
    let mut o = Overrides::default();
    s.take_hold(&mut o);
    assert_eq!(s.hold, default);
    o.paper = true;
    s.take_hold(&mut o);
    assert_eq!(s.hold, PAPER_HOLD_S);
    o.hold = Some(2.0);
    s.take_hold(&mut o);
    assert_eq!((s.hold, o.hold), (2.0, None));
}

/// A missing file and one that is not UTF-8, in one line naming the file.
#[test]
fn unreadable_files_are_named_in_one_line() {
    let dir = common::scratch("stress_options");
    let bad = dir.join("latin1.toml");
    std::fs::write(&bad, b"name = \"caf\xe9\"\n").unwrap();
    let f = bad.to_str().unwrap();
    assert_eq!(
        Scenario::read_text(f).unwrap_err(),
        format!("{f}: is not UTF-8 text; a scenario file is TOML in UTF-8")
    );
    let missing = dir.join("nosuch.toml");
    let m = missing.to_str().unwrap();
    let e = Scenario::read_text(m).unwrap_err();
    assert!(
        e.starts_with(&format!("{m}: cannot read the file: ")),
        "{e}"
    );
    assert!(!e.contains('\n'));
}
