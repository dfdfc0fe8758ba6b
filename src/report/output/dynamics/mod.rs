//! Writers for the `trajred dynamics` report ([`crate::report::dynamics::Report`]), one per
//! format: the console text, the JSON and the log–log SVG of trajectory error against
//! the step.

pub mod json;
pub mod svg;
pub mod table;
