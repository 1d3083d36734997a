//! What a stored text's silence means: the defaults of the root, growth and penetration tables
//! when the rule was set (`baseline.toml`), not the program's current ones. A folder's canonical
//! physics leaves these values out ([`crate::ensemble::physics`]); a growth file written before a
//! key existed reads it as the baseline's value. Either way a default that changes later leaves
//! the meaning of what was stored alone.

const BASELINE: &str = include_str!("baseline.toml");

/// One table of the baseline (`root`, `growth` or `penetration`; empty for any other name).
pub fn baseline(name: &str) -> toml::Table {
    let all: toml::Table = toml::from_str(BASELINE).expect("baseline.toml parses");
    match all.get(name) {
        Some(toml::Value::Table(t)) => t.clone(),
        _ => toml::Table::new(),
    }
}

/// `table` with every key of `base` it lacks added, at the baseline's value.
pub fn fill_missing(table: &mut toml::Table, base: toml::Table) {
    for (k, v) in base {
        table.entry(k).or_insert(v);
    }
}
