//! The document: a scenario as the user gave it (a JSON-like value: what Python hands over or a
//! parsed TOML file), with its kind decided once, here, from its top-level tables:
//! `[teleop]` → Chapter 4, `[setpoint]` → Chapter 5, neither → a Chapter 2–3 network.

use serde_json::Value;

use crate::error::SimError;

/// Deepest nesting of tables and arrays a document may have (the deepest format path,
/// `edges.<key>.delay.terms.<k>.…`, is far shallower; the limit keeps every recursive reader
/// safe from hostile input).
pub const MAX_DEPTH: usize = 64;

/// Which chapter's engine runs a document.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Chapters 2–3: robots on a communication graph (`robots`, `edges`, `coupling`, `trajectory`).
    Network,
    /// Chapter 4: a master and a slave (`[teleop]`).
    Teleop,
    /// Chapter 5: one robot and its set-point controller across a delayed network (`[setpoint]`).
    Setpoint,
}

impl Kind {
    /// `"network"`, `"teleop"` or `"setpoint"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Network => "network",
            Self::Teleop => "teleop",
            Self::Setpoint => "setpoint",
        }
    }
}

/// A document read once: a table whose nesting is bounded, and its [`Kind`].
///
/// ```
/// use netrobots_experiment::{Document, Kind};
/// let doc = Document::read(serde_json::json!({"name": "x", "setpoint": {}})).unwrap();
/// assert_eq!(doc.kind(), Kind::Setpoint);
/// let both = serde_json::json!({"teleop": {}, "setpoint": {}});
/// assert_eq!(Document::read(both).unwrap_err().path(), "setpoint");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Document {
    kind: Kind,
    value: Value,
}

impl Document {
    /// Checks that `value` is a table nested at most [`MAX_DEPTH`] deep and decides its kind.
    pub fn read(value: Value) -> Result<Self, SimError> {
        let Value::Object(map) = &value else {
            return Err(SimError::invalid(
                "(scenario)",
                crate::spec::brief(&value),
                "a scenario is a table of fields",
            ));
        };
        if let Some(path) = too_deep(&value) {
            return Err(SimError::invalid(
                path,
                "(nested deeper)",
                format!("a scenario is nested at most {MAX_DEPTH} levels deep"),
            ));
        }
        let kind = match (map.contains_key("teleop"), map.contains_key("setpoint")) {
            (true, true) => {
                return Err(SimError::invalid(
                    "setpoint",
                    "(a table)",
                    "a scenario has at most one of the tables teleop (Chapter 4) and setpoint (Chapter 5)",
                ));
            }
            (true, false) => Kind::Teleop,
            (false, true) => Kind::Setpoint,
            (false, false) => Kind::Network,
        };
        Ok(Self { kind, value })
    }

    /// The chapter whose engine runs it.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// The document as given.
    pub fn value(&self) -> &Value {
        &self.value
    }
}

/// The path of the first value nested deeper than [`MAX_DEPTH`] (an explicit stack: no recursion).
fn too_deep(root: &Value) -> Option<String> {
    let mut stack: Vec<(&Value, usize, String)> = vec![(root, 0, String::new())];
    while let Some((v, depth, path)) = stack.pop() {
        let children: Box<dyn Iterator<Item = (String, &Value)>> = match v {
            Value::Object(m) => Box::new(m.iter().map(|(k, v)| (k.clone(), v))),
            Value::Array(a) => Box::new(a.iter().enumerate().map(|(i, v)| (i.to_string(), v))),
            _ => continue,
        };
        if depth >= MAX_DEPTH {
            return Some(if path.is_empty() { "(scenario)".into() } else { path });
        }
        for (k, child) in children {
            let p = if path.is_empty() { k } else { format!("{path}.{k}") };
            stack.push((child, depth + 1, p));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_is_bounded_without_recursion() {
        let mut v = serde_json::json!(1.0);
        for _ in 0..MAX_DEPTH {
            v = serde_json::json!({ "a": v });
        }
        // MAX_DEPTH tables around a number: allowed; one more is refused, naming the path.
        assert!(Document::read(v.clone()).is_ok());
        let e = Document::read(serde_json::json!({ "b": v })).unwrap_err();
        assert!(e.path().starts_with("b.a.a"), "{e}");
        assert_eq!(e.path().split('.').count(), MAX_DEPTH);
    }

    #[test]
    fn the_kind_is_decided_by_the_tables() {
        let k = |v| Document::read(v).unwrap().kind();
        assert_eq!(k(serde_json::json!({"robots": []})), Kind::Network);
        assert_eq!(k(serde_json::json!({"teleop": {}})), Kind::Teleop);
        assert!(Document::read(serde_json::json!([1])).is_err());
    }
}
