//! The outputs of `trajred fuzz --links N --moving`
//! ([`crate::report::fuzz::chain_moving`]): `fuzz.csv` (the n-link fuzz's columns,
//! [`super::fuzz_chain`], and three more, one row a scene, deterministic) and the
//! console table (the n-link fuzz's, with the contacts by cause).
//!
//! The three columns after the n-link fuzz's: `contact_kind` (`appeared on arm`, the
//! scene's; `other`, the controller's; empty without contact), `appearing` (`yes` when
//! some ball appears after `t = 0`) and `obstacle_prediction`. `min_clearance_m` is the
//! least whole-arm clearance recomputed from the run's CSV `q1..qn` with each ball where
//! its known path puts it at the row's time.

use super::csv_text;
use super::fuzz_chain::{cells, line, EXTRA};
use crate::report::fuzz::chain::ChainFuzzRun;
use crate::report::fuzz::chain_moving::ChainMovingRun;
use crate::report::fuzz::moving::ContactKind;
use ::csv::{QuoteStyle, WriterBuilder};

/// The columns after the n-link fuzz's.
pub const MOVING_EXTRA: &str = "contact_kind,appearing,obstacle_prediction";

/// The word of a contact's cause in `fuzz.csv`.
fn kind(k: Option<ContactKind>) -> &'static str {
    match k {
        Some(ContactKind::AppearedOnArm) => "appeared on arm",
        Some(ContactKind::Other) => "other",
        None => "",
    }
}

/// The text of the n-link moving fuzz's `fuzz.csv`.
pub fn csv(runs: &[ChainMovingRun]) -> String {
    csv_text(WriterBuilder::new().quote_style(QuoteStyle::Never), |w| {
        let header = format!("{},{EXTRA},{MOVING_EXTRA}", super::fuzz::HEADER);
        w.write_record(header.split(','))?;
        for r in runs {
            let mut row = cells(&r.chain);
            row.extend([
                kind(r.contact).to_string(),
                if r.appearing { "yes" } else { "no" }.to_string(),
                r.prediction.to_string(),
            ]);
            w.write_record(row)?;
        }
        Ok(())
    })
}

/// The console table of `fuzz --links links --moving --seed seed`: the n-link fuzz's,
/// its contacts split by cause (the scene's: a ball appearing within its braking
/// distance of the arm; the controller's: any other).
pub fn table((links, seed): (usize, u64), runs: &[ChainMovingRun]) -> String {
    let chain: Vec<ChainFuzzRun> = runs.iter().map(|r| r.chain.clone()).collect();
    let base = super::fuzz_chain::table((links, seed), &chain);
    let count = |k: ContactKind| {
        runs.iter()
            .filter(|r| r.chain.run.started() && r.contact == Some(k))
            .count()
    };
    let appearing = runs.iter().filter(|r| r.appearing).count();
    let mut out = String::new();
    for (i, l) in base.lines().enumerate() {
        if i == 0 {
            let head = l.replacen(
                &format!("--links {links} --seed"),
                &format!("--links {links} --moving --seed"),
                1,
            );
            out.push_str(&format!(
                "{head}, {appearing} with a ball appearing later\n"
            ));
            continue;
        }
        out.push_str(l);
        out.push('\n');
        if l.starts_with("with a contact") {
            line(
                &mut out,
                "  a ball appearing on the arm (the scene's)",
                count(ContactKind::AppearedOnArm).to_string(),
            );
            line(
                &mut out,
                "  other (the controller's)",
                count(ContactKind::Other).to_string(),
            );
        }
    }
    out
}
