//! Key paths into a scenario document (`plant.mismatch.mass_scale`, `obstacles[0].offset[1]`,
//! `runs[*].horizon`) and setting a value at one.

/// One step of a key path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment {
    /// A table's key.
    Key(String),
    /// One element of an array.
    Index(usize),
    /// Every element of an array (`[*]`).
    All,
}

/// A parsed key path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyPath(pub Vec<Segment>);

impl KeyPath {
    /// Parses `a.b[2].c` or `a[*].b`: bare keys (letters, digits, `_`, `-`) joined by dots,
    /// each optionally followed by `[index]` or `[*]`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut segments = Vec::new();
        if text.is_empty() {
            return Err("an empty key".into());
        }
        for part in text.split('.') {
            let (name, mut rest) = match part.find('[') {
                Some(i) => part.split_at(i),
                None => (part, ""),
            };
            if name.is_empty()
                || !name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(format!(
                    "`{part}` is not a key (bare TOML keys joined by dots, with [index] or [*])"
                ));
            }
            segments.push(Segment::Key(name.to_string()));
            while !rest.is_empty() {
                let close = rest
                    .find(']')
                    .filter(|_| rest.starts_with('['))
                    .ok_or_else(|| format!("`{part}`: unbalanced brackets"))?;
                let inner = &rest[1..close];
                segments.push(match inner {
                    "*" => Segment::All,
                    _ => Segment::Index(
                        inner
                            .parse()
                            .map_err(|_| format!("`{part}`: [{inner}] is not an index or [*]"))?,
                    ),
                });
                rest = &rest[close + 1..];
            }
        }
        Ok(Self(segments))
    }

    /// Writes `value` at this path in `doc`, creating missing tables on the way (the scenario
    /// reader then refuses a key it does not know). An index must exist; `[*]` needs at least
    /// one element.
    pub fn set(&self, doc: &mut toml::Table, value: &toml::Value) -> Result<(), String> {
        let Some(Segment::Key(first)) = self.0.first() else {
            return Err("a key path starts with a key".into());
        };
        set_in_table(doc, first, &self.0[1..], value)
    }
}

fn set_in_table(
    table: &mut toml::Table,
    key: &str,
    rest: &[Segment],
    value: &toml::Value,
) -> Result<(), String> {
    if rest.is_empty() {
        table.insert(key.to_string(), value.clone());
        return Ok(());
    }
    let entry = table
        .entry(key.to_string())
        .or_insert_with(|| match rest[0] {
            Segment::Key(_) => toml::Value::Table(toml::Table::new()),
            _ => toml::Value::Array(Vec::new()),
        });
    set_in_value(entry, key, rest, value)
}

fn set_in_value(
    node: &mut toml::Value,
    name: &str,
    rest: &[Segment],
    value: &toml::Value,
) -> Result<(), String> {
    let Some((head, tail)) = rest.split_first() else {
        *node = value.clone();
        return Ok(());
    };
    match (head, node) {
        (Segment::Key(k), toml::Value::Table(t)) => set_in_table(t, k, tail, value),
        (Segment::Key(k), other) => Err(format!(
            "`{name}` is a {}, not a table: it has no key `{k}`",
            other.type_str()
        )),
        (Segment::Index(i), toml::Value::Array(items)) => {
            let len = items.len();
            let item = items.get_mut(*i).ok_or_else(|| {
                format!("`{name}` has {len} elements, no [{i}] (give the whole list instead)")
            })?;
            set_in_value(item, name, tail, value)
        }
        (Segment::All, toml::Value::Array(items)) => {
            if items.is_empty() {
                return Err(format!("`{name}` is empty: [*] has nothing to set"));
            }
            for item in items.iter_mut() {
                set_in_value(item, name, tail, value)?;
            }
            Ok(())
        }
        (_, other) => Err(format!(
            "`{name}` is a {}, not an array: it has no elements",
            other.type_str()
        )),
    }
}
