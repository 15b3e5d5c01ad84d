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

/// A field path that names nothing the document or its defaults have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("path {path} does not exist ({why})")]
pub struct PathError {
    /// The full path.
    pub path: String,
    /// Which segment failed.
    pub why: String,
}

/// Sets the field at `path` of `doc` to `new` — the one assignment rule of `Scenario.set`
/// and of sweeps. Segments are table keys or array indices joined by dots; every segment but
/// the last must name a table or array that `doc` has or its `defaults` (the normalized
/// document) has: a table found only among the defaults is created empty (its other fields
/// stay defaults), a number where the defaults hold a vector (a gain × identity addressed
/// element-wise) is expanded to that vector first. The last segment may name a field neither
/// has (an optional field: the document's validation decides). An index must exist.
///
/// ```
/// use netrobots_experiment::document::assign;
/// let defaults = serde_json::json!({"dt": 1e-3, "edges": {"1->2": {"d": 1.0, "weight": 1.0}},
///                                   "robots": [{"q0": [0.0, 1.0], "K": [2.0, 2.0]}]});
/// let mut v = serde_json::json!({"dt": 1e-3, "edges": {}, "robots": [{"q0": [0.0, 1.0], "K": 2.0}]});
/// assign(&mut v, &defaults, "edges.1->2.d", serde_json::json!(0.7)).unwrap();
/// assign(&mut v, &defaults, "robots.0.q0.1", serde_json::json!(2.0)).unwrap();
/// assign(&mut v, &defaults, "robots.0.K.1", serde_json::json!(3.0)).unwrap();
/// assert_eq!(v["edges"]["1->2"], serde_json::json!({"d": 0.7}));
/// assert_eq!(v["robots"][0]["q0"][1], 2.0);
/// assert_eq!(v["robots"][0]["K"], serde_json::json!([2.0, 3.0]));
/// let e = assign(&mut v, &defaults, "robots.1.q0", serde_json::json!(0)).unwrap_err();
/// assert_eq!(e.why, "index 1 out of range: robots has 1");
/// let e = assign(&mut v, &defaults, "dt.x", serde_json::json!(0)).unwrap_err();
/// assert_eq!(e.why, "dt is 0.001, it has no fields");
/// ```
pub fn assign(doc: &mut Value, defaults: &Value, path: &str, new: Value) -> Result<(), PathError> {
    let fail = |why: String| PathError {
        path: path.to_owned(),
        why,
    };
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err(fail(
            "a path is table keys and array indices joined by dots".into(),
        ));
    }
    let parts: Vec<&str> = path.split('.').collect();
    let mut node = doc;
    let mut fnode = Some(defaults);
    let mut walked = String::new();
    for (depth, part) in parts.iter().copied().enumerate() {
        let last = depth + 1 == parts.len();
        let here = if walked.is_empty() {
            "the scenario".to_owned()
        } else {
            walked.clone()
        };
        let fchild = fnode.and_then(|f| match f {
            Value::Object(m) => m.get(part),
            Value::Array(a) => part.parse::<usize>().ok().and_then(|i| a.get(i)),
            _ => None,
        });
        node = match node {
            Value::Object(map) => {
                if last {
                    map.insert(part.to_owned(), new);
                    return Ok(());
                }
                let existing = map.get(part);
                if !matches!(existing, Some(Value::Object(_) | Value::Array(_))) {
                    let made = match (existing, fchild) {
                        (_, Some(Value::Array(a))) => Value::Array(a.clone()),
                        (None, Some(Value::Object(_))) => Value::Object(Default::default()),
                        (None, _) => return Err(fail(format!("no field {part} in {here}"))),
                        (Some(v), _) => {
                            let at = if walked.is_empty() {
                                part.to_owned()
                            } else {
                                format!("{walked}.{part}")
                            };
                            return Err(fail(format!(
                                "{at} is {}, it has no fields",
                                crate::spec::brief(v)
                            )));
                        }
                    };
                    map.insert(part.to_owned(), made);
                }
                map.get_mut(part).expect("present or just inserted")
            }
            Value::Array(items) => {
                let len = items.len();
                let i: usize = part
                    .parse()
                    .map_err(|_| fail(format!("{part} is not an index into {here}")))?;
                let item = items
                    .get_mut(i)
                    .ok_or_else(|| fail(format!("index {i} out of range: {here} has {len}")))?;
                if last {
                    *item = new;
                    return Ok(());
                }
                item
            }
            other => {
                return Err(fail(format!(
                    "{here} is {}, it has no fields",
                    crate::spec::brief(other)
                )));
            }
        };
        fnode = fchild;
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(part);
    }
    unreachable!("the last segment returns")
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
            return Some(if path.is_empty() {
                "(scenario)".into()
            } else {
                path
            });
        }
        for (k, child) in children {
            let p = if path.is_empty() {
                k
            } else {
                format!("{path}.{k}")
            };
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
