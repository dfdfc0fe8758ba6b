//! Where in the file a validation error's key stands: the checks after parsing know the
//! key path (`obstacles[0].radius_m`), and this finds its line and column in the text, as
//! the parser's own errors give them. Also the hint for an array of tables written as a
//! plain table (`[obstacles]` for `[[obstacles]]`).

use super::ScenarioError;
use toml::de::{DeTable, DeValue};

/// The tables that are arrays of tables in a scenario file.
const ARRAYS_OF_TABLES: [&str; 3] = ["obstacles", "via", "robot.links"];

/// `e` with ` (line L, column C)` of its key's value in `text` appended, when the key
/// names a place in the file and the message does not give one already; and with a
/// hint when an array of tables was written as a plain table.
pub(super) fn located(mut e: ScenarioError, text: &str) -> ScenarioError {
    if ARRAYS_OF_TABLES.contains(&e.key.as_str())
        && e.message.contains("invalid type: map, expected a sequence")
    {
        e.message
            .push_str(&format!("; did you mean `[[{}]]`?", e.key));
        return e;
    }
    if e.key.is_empty() || e.message.contains("(line ") {
        return e;
    }
    if let Some(at) = offset(text, &e.key) {
        let (line, column) = super::raw::line_column(text, at);
        e.message
            .push_str(&format!(" (line {line}, column {column})"));
    }
    e
}

/// The byte offset in `text` of the value at `key` (`a.b[2].c`), if the text has it.
fn offset(text: &str, key: &str) -> Option<usize> {
    let root = DeTable::parse(text).ok()?;
    let mut table = root.get_ref();
    let mut at = None;
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let (name, index) = match part.split_once('[') {
            Some((name, rest)) => (name, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (*part, None),
        };
        let mut value = table.get(name)?;
        if let Some(k) = index {
            match value.get_ref() {
                DeValue::Array(items) => value = items.get(k)?,
                _ => return None,
            }
        }
        at = Some(value.span().start);
        if i + 1 < parts.len() {
            match value.get_ref() {
                DeValue::Table(t) => table = t,
                _ => return None,
            }
        }
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(key: &str, message: &str) -> ScenarioError {
        ScenarioError {
            file: "x.toml".into(),
            key: key.into(),
            message: message.into(),
        }
    }

    #[test]
    fn a_key_after_parsing_gets_the_line_of_its_value() {
        let text = "name = \"x\"\n[[obstacles]]\nshape = \"ball\"\nradius_m = -0.05\n";
        let e = located(error("obstacles[0].radius_m", "-0.05 must be > 0"), text);
        assert_eq!(e.message, "-0.05 must be > 0 (line 4, column 12)");
        // A key the file does not have, or a message with a place already: unchanged.
        let e = located(error("stress.seed", "must be ≥ 0"), text);
        assert_eq!(e.message, "must be ≥ 0");
        let e = located(error("obstacles", "bad (line 2, column 1)"), text);
        assert_eq!(e.message, "bad (line 2, column 1)");
    }

    #[test]
    fn a_plain_table_for_an_array_of_tables_gets_a_hint() {
        let e = located(
            error(
                "obstacles",
                "invalid type: map, expected a sequence (line 7, column 1)",
            ),
            "",
        );
        assert!(
            e.message.ends_with("did you mean `[[obstacles]]`?"),
            "{}",
            e.message
        );
    }
}
