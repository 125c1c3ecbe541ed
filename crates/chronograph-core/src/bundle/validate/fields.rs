//! The field checks every record rule is made of: objects, strings, keyed texts, vocabulary
//! values, media paths, arrays, numbers and indices, each error noted at its field's path.

use super::{Check, FieldError, check_media_path, join};
use crate::json::RECORD;
use crate::metrics::text::key;
use serde_json::{Map, Value};
use std::str::FromStr;

impl Check<'_> {
    pub(super) fn err(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.errors
            .push(FieldError::new(self.file, self.line, field, message));
    }

    pub(super) fn object<'v>(
        &mut self,
        v: &'v Value,
        field: &str,
    ) -> Option<&'v Map<String, Value>> {
        let o = v.as_object();
        if o.is_none() {
            self.err(
                if field.is_empty() { RECORD } else { field },
                "must be a JSON object",
            );
        }
        o
    }

    /// A string field; `required` says whether it may be absent.
    pub(super) fn string<'v>(
        &mut self,
        obj: &'v Map<String, Value>,
        path: &str,
        name: &str,
        required: bool,
    ) -> Option<&'v str> {
        match obj.get(name) {
            Some(Value::String(s)) => Some(s),
            None if !required => None,
            None => {
                self.err(join(path, name), "is missing");
                None
            }
            Some(_) => {
                self.err(join(path, name), "must be a string");
                None
            }
        }
    }

    pub(super) fn nonempty(
        &mut self,
        obj: &Map<String, Value>,
        path: &str,
        name: &str,
    ) -> Option<String> {
        let s = self.string(obj, path, name, true)?;
        if s.trim().is_empty() {
            self.err(join(path, name), "must not be empty");
            return None;
        }
        Some(s.to_string())
    }

    /// A string whose `key` (docs/metrics.md § Text comparison) is not empty, so that scoring keeps
    /// it.
    pub(super) fn keyed(&mut self, obj: &Map<String, Value>, path: &str, name: &str) {
        let Some(s) = self.string(obj, path, name, true) else {
            return;
        };
        if self.keyed.contains(s) {
            return;
        }
        if key(s).is_empty() {
            self.err(
                join(path, name),
                format!(
                    "{} has no scoring key (it is empty, punctuation, digits or stop words only)",
                    serde_json::to_string(s).unwrap_or_default()
                ),
            );
        } else {
            self.keyed.insert(s.into());
        }
    }

    pub(super) fn vocab<T: FromStr<Err = String>>(
        &mut self,
        obj: &Map<String, Value>,
        path: &str,
        name: &str,
    ) -> Option<T> {
        let s = self.string(obj, path, name, true)?;
        match s.parse() {
            Ok(v) => Some(v),
            Err(e) => {
                self.err(join(path, name), e);
                None
            }
        }
    }

    /// A media path: relative to the bundle root, and never leaving it.
    pub(super) fn media_path(&mut self, field: &str, v: &Value) {
        let Some(p) = v.as_str() else {
            self.err(field, "must be a string (a path inside the bundle)");
            return;
        };
        if let Err(why) = check_media_path(p) {
            self.err(field, why);
        }
    }

    pub(super) fn media_paths(&mut self, obj: &Map<String, Value>, path: &str, name: &str) {
        match obj.get(name) {
            None => {}
            Some(Value::Array(items)) => {
                for (i, v) in items.iter().enumerate() {
                    self.media_path(&format!("{}[{i}]", join(path, name)), v);
                }
            }
            Some(_) => self.err(join(path, name), "must be an array of paths"),
        }
    }

    pub(super) fn array<'v>(
        &mut self,
        obj: &'v Map<String, Value>,
        path: &str,
        name: &str,
        required: bool,
    ) -> &'v [Value] {
        match obj.get(name) {
            Some(Value::Array(a)) => a,
            None if !required => &[],
            None => {
                self.err(join(path, name), "is missing");
                &[]
            }
            Some(_) => {
                self.err(join(path, name), "must be an array");
                &[]
            }
        }
    }

    pub(super) fn numbers<const N: usize>(&mut self, field: &str, v: &Value) -> Option<[f64; N]> {
        let arr = v.as_array().filter(|a| a.len() == N);
        let nums: Option<Vec<f64>> = arr.and_then(|a| a.iter().map(Value::as_f64).collect());
        match nums {
            Some(n) if n.iter().all(|x| x.is_finite()) => n.try_into().ok(),
            _ => {
                self.err(field, format!("must be an array of {N} numbers"));
                None
            }
        }
    }

    pub(super) fn index(&mut self, obj: &Map<String, Value>, path: &str, expected: usize) {
        let field = join(path, "index");
        match obj.get("index") {
            Some(Value::Number(n)) if n.as_u64() == Some(expected as u64) => {}
            Some(Value::Number(n)) if n.is_u64() || n.is_i64() => self.err(
                field,
                format!("is {n}, but must equal its position {expected}"),
            ),
            Some(v) => self.err(field, format!("must be the integer {expected}, not {v}")),
            None => self.err(field, "is missing"),
        }
    }
}
