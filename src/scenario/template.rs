//! `trajred show NAME --full`: a scenario file with every key of the format, from the
//! one key table behind the schema ([`super::schema::TABLES`]), so the two stay in step.
//! The keys the scenario sets keep their values; every other key is written commented
//! out with its default, so the template parses to the same scenario. Each key carries
//! its unit, default and meaning as a comment.

use super::schema::{children, Key, Table, TABLES};

/// The complete template of the scenario file `text`; the error is the parser's, when
/// `text` is not TOML.
pub fn full(text: &str) -> Result<String, toml::de::Error> {
    let doc: toml::Table = text.parse()?;
    let mut out = String::from(
        "# Every key of a trajred scenario file (`trajred schema` gives the same keys as a\n\
         # JSON Schema). Keys set by this scenario are written plainly; every other key is\n\
         # commented out at its default: uncomment it to change it.\n",
    );
    write_table(&mut out, &TABLES[0], &doc, "", false);
    Ok(out)
}

/// One key as a line: `name = value` when set, `# name = default` otherwise (or its
/// default in words when it is not one value), then the unit, default and meaning.
fn key_line(out: &mut String, k: &Key, set: Option<&toml::Value>, commented: bool) {
    let default = if k.default.is_empty() {
        "none"
    } else {
        k.default
    };
    let note = format!("# [{}] default: {default}. {}", k.unit, k.about);
    match set {
        Some(v) if !commented => out.push_str(&format!("{} = {v}  {note}\n", k.name)),
        _ if super::schema::default_value(k.default).is_some() => {
            out.push_str(&format!("# {} = {}  {note}\n", k.name, k.default));
        }
        _ => out.push_str(&format!("# {}  {note}\n", k.name)),
    }
}

/// Table `t` (with the header `header`, `""` for the top level) as found in `doc`, then
/// its child tables: each entry of an array of tables, or one commented-out entry when
/// there are none. `commented` writes everything as comments.
fn write_table(out: &mut String, t: &Table, doc: &toml::Table, header: &str, commented: bool) {
    if !header.is_empty() {
        let hash = if commented { "# " } else { "" };
        out.push_str(&format!("\n{hash}{header}\n# {}\n", t.about));
    }
    for k in t.keys {
        key_line(out, k, doc.get(k.name), commented);
    }
    for child in children(t.path) {
        let name = child.path.rsplit('.').next().unwrap_or(child.path);
        if !child.many {
            let inner = match doc.get(name) {
                Some(toml::Value::Table(inner)) => inner.clone(),
                _ => toml::Table::new(),
            };
            write_table(out, child, &inner, &format!("[{}]", child.path), commented);
            continue;
        }
        let header = format!("[[{}]]", child.path);
        let entries: Vec<&toml::Table> = match doc.get(name) {
            Some(toml::Value::Array(a)) => a.iter().filter_map(|v| v.as_table()).collect(),
            _ => Vec::new(),
        };
        if entries.is_empty() {
            write_table(out, child, &toml::Table::new(), &header, true);
        }
        for entry in entries {
            write_table(out, child, entry, &header, commented);
        }
    }
}
