//! The predicted trace and evidence as read leniently: their records, the fields each reads from
//! its JSON object, and the readers from JSON text or a structured prediction's value.

use super::lenient::{Center, Checked, FromObject, Index, ListOf, ObjectOr, Str};
use serde::de::{Deserialize, MapAccess};
use serde_json::Value;
use std::borrow::Cow;

/// Reads an object's fields: `$field => |value: Type| action` for the wanted keys; every other
/// value is checked and dropped. Of duplicate keys the last wins, as each one is assigned.
macro_rules! read_fields {
    ($map:ident, { $($key:literal => $ty:ty => |$v:ident| $body:expr),+ $(,)? }) => {
        while let Some(Str(key)) = $map.next_key::<Str<'de>>()? {
            match key.as_deref() {
                $(Some($key) => {
                    let $v: $ty = $map.next_value()?;
                    $body;
                })+
                _ => {
                    $map.next_value::<Checked>()?;
                }
            }
        }
    };
}

/// A predicted trace as read leniently.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredTrace<'v> {
    pub states: Vec<PredState<'v>>,
    pub actions: Vec<PredAction<'v>>,
}

/// A predicted state; `index` is `Some` only for a JSON integer that is not negative.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredState<'v> {
    pub index: Option<u64>,
    pub has_integer_index: bool,
    pub description: Cow<'v, str>,
    pub nodes: Vec<PredNode<'v>>,
    pub edges: Vec<PredEdge<'v>>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredNode<'v> {
    pub name: Cow<'v, str>,
    pub state: Cow<'v, str>,
    pub center: Option<[f64; 3]>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredEdge<'v> {
    pub source: Cow<'v, str>,
    pub relation: Cow<'v, str>,
    pub target: Cow<'v, str>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredAction<'v> {
    pub index: Option<u64>,
    pub has_integer_index: bool,
    pub verb: Cow<'v, str>,
    pub target: Cow<'v, str>,
}

/// One predicted evidence object.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredEvidence<'v> {
    pub label: Cow<'v, str>,
    pub content: Cow<'v, str>,
}

impl<'de> FromObject<'de> for PredNode<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut n = PredNode::default();
        read_fields!(map, {
            "name" => Str<'de> => |v| n.name = v.or_empty(),
            "state" => Str<'de> => |v| n.state = v.or_empty(),
            "center" => Center => |v| n.center = v.0,
        });
        Ok(n)
    }
}

impl<'de> FromObject<'de> for PredEdge<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut e = PredEdge::default();
        read_fields!(map, {
            "source" => Str<'de> => |v| e.source = v.or_empty(),
            "relation" => Str<'de> => |v| e.relation = v.or_empty(),
            "target" => Str<'de> => |v| e.target = v.or_empty(),
        });
        Ok(e)
    }
}

impl<'de> FromObject<'de> for PredState<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut s = PredState::default();
        read_fields!(map, {
            "index" => Index => |v| (s.has_integer_index, s.index) = (v.0, v.1),
            "description" => Str<'de> => |v| s.description = v.or_empty(),
            "nodes" => ListOf<PredNode<'de>> => |v| s.nodes = v.or_empty(),
            "edges" => ListOf<PredEdge<'de>> => |v| s.edges = v.or_empty(),
        });
        Ok(s)
    }
}

impl<'de> FromObject<'de> for PredAction<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut a = PredAction::default();
        read_fields!(map, {
            "index" => Index => |v| (a.has_integer_index, a.index) = (v.0, v.1),
            "verb" => Str<'de> => |v| a.verb = v.or_empty(),
            "target" => Str<'de> => |v| a.target = v.or_empty(),
        });
        Ok(a)
    }
}

impl<'de> FromObject<'de> for PredEvidence<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut e = PredEvidence::default();
        read_fields!(map, {
            "label" => Str<'de> => |v| e.label = v.or_empty(),
            "content" => Str<'de> => |v| e.content = v.or_empty(),
        });
        Ok(e)
    }
}

/// A trace document: `states` is `Some` only when it is an array.
struct TraceFields<'de> {
    states: Option<Vec<PredState<'de>>>,
    actions: Vec<PredAction<'de>>,
}

impl<'de> FromObject<'de> for TraceFields<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut t = TraceFields {
            states: None,
            actions: Vec::new(),
        };
        read_fields!(map, {
            "states" => ListOf<PredState<'de>> => |v| t.states = v.0,
            "actions" => ListOf<PredAction<'de>> => |v| t.actions = v.or_empty(),
        });
        Ok(t)
    }
}

fn trace_of(doc: ObjectOr<TraceFields<'_>>) -> Option<PredTrace<'_>> {
    let t = doc.0?;
    Some(PredTrace {
        states: t.states?,
        actions: t.actions,
    })
}

/// Reads a trace from JSON text; `None` unless it is valid JSON, an object with a `states` array.
pub fn read_trace_json(text: &str) -> Option<PredTrace<'_>> {
    trace_of(serde_json::from_str(text).ok()?)
}

/// Reads a structured prediction's `trace`; `None` unless it is an object with a `states` array.
pub fn read_trace(doc: &Value) -> Option<PredTrace<'_>> {
    trace_of(ObjectOr::deserialize(doc).ok()?)
}

/// The object elements of an evidence array in JSON text; anything else holds no evidence.
pub fn read_evidence_json(text: &str) -> Vec<PredEvidence<'_>> {
    serde_json::from_str::<ListOf<PredEvidence<'_>>>(text)
        .map(ListOf::or_empty)
        .unwrap_or_default()
}

/// The object elements of a structured prediction's `evidence` array.
pub fn read_evidence(doc: Option<&Value>) -> Vec<PredEvidence<'_>> {
    doc.and_then(|d| ListOf::<PredEvidence<'_>>::deserialize(d).ok())
        .map(ListOf::or_empty)
        .unwrap_or_default()
}
