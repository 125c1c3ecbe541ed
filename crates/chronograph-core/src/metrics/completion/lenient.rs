//! The lenient reader's values. Traces are read with serde visitors straight from the JSON text
//! (or from a structured prediction's value), borrowing strings where they have no escapes. Every
//! value is walked to its end, kept or not (`Checked`), so the document is held to the same strict
//! JSON as everywhere else: escapes, number range and nesting depth are checked by serde_json as
//! it reads them; an element of the wrong type is dropped, a missing or non-string string is
//! empty, a `center` that is not three numbers is absent.

use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use std::borrow::Cow;
use std::fmt;

/// Any JSON value, walked to its end and kept nowhere.
pub(super) struct Checked;

impl<'de> Deserialize<'de> for Checked {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(CheckedVisitor)
    }
}

struct CheckedVisitor;

impl<'de> Visitor<'de> for CheckedVisitor {
    type Value = Checked;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_bool<E>(self, _: bool) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_str<E>(self, _: &str) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_unit<E>(self) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Checked, A::Error> {
        while seq.next_element::<Checked>()?.is_some() {}
        Ok(Checked)
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Checked, A::Error> {
        while map.next_key::<Checked>()?.is_some() {
            map.next_value::<Checked>()?;
        }
        Ok(Checked)
    }
}

/// Implements the scalar `visit_*` methods of a lenient visitor: any of them gives `$value`.
macro_rules! scalars_give {
    ($value:expr) => {
        fn visit_bool<E>(self, _: bool) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_i64<E>(self, _: i64) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_u64<E>(self, _: u64) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_f64<E>(self, _: f64) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_str<E>(self, _: &str) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_unit<E>(self) -> Result<Self::Value, E> {
            Ok($value)
        }
    };
}

/// Implements `visit_seq` and `visit_map` of a lenient visitor that wants neither: the value is
/// walked to its end and gives `$value`.
macro_rules! containers_give {
    ($value:expr) => {
        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
            CheckedVisitor.visit_seq(seq)?;
            Ok($value)
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
            CheckedVisitor.visit_map(map)?;
            Ok($value)
        }
    };
}

/// A string field: `Some` only for a JSON string.
pub(super) struct Str<'de>(pub(super) Option<Cow<'de, str>>);

impl<'de> Deserialize<'de> for Str<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Str<'de>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a string")
            }
            fn visit_borrowed_str<E>(self, s: &'de str) -> Result<Str<'de>, E> {
                Ok(Str(Some(Cow::Borrowed(s))))
            }
            fn visit_string<E>(self, s: String) -> Result<Str<'de>, E> {
                Ok(Str(Some(Cow::Owned(s))))
            }
            fn visit_str<E>(self, s: &str) -> Result<Str<'de>, E> {
                Ok(Str(Some(Cow::Owned(s.to_string()))))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            fn visit_i64<E>(self, _: i64) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            fn visit_u64<E>(self, _: u64) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            fn visit_f64<E>(self, _: f64) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            fn visit_unit<E>(self) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            containers_give!(Str(None));
        }
        d.deserialize_any(V)
    }
}

impl<'de> Str<'de> {
    pub(super) fn or_empty(self) -> Cow<'de, str> {
        self.0.unwrap_or(Cow::Borrowed(""))
    }
}

/// An `index`: whether it is a JSON integer, and its value when it is one that is not negative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Index(pub(super) bool, pub(super) Option<u64>);

impl<'de> Deserialize<'de> for Index {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Index;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an integer")
            }
            fn visit_u64<E>(self, v: u64) -> Result<Index, E> {
                Ok(Index(true, Some(v)))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Index, E> {
                Ok(Index(true, u64::try_from(v).ok()))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Index, E> {
                Ok(Index(false, None))
            }
            fn visit_f64<E>(self, _: f64) -> Result<Index, E> {
                Ok(Index(false, None))
            }
            fn visit_str<E>(self, _: &str) -> Result<Index, E> {
                Ok(Index(false, None))
            }
            fn visit_unit<E>(self) -> Result<Index, E> {
                Ok(Index(false, None))
            }
            containers_give!(Index(false, None));
        }
        d.deserialize_any(V)
    }
}

/// A number, as `Value::as_f64` reads one; `None` for anything else.
struct Num(Option<f64>);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Num;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number")
            }
            fn visit_u64<E>(self, v: u64) -> Result<Num, E> {
                Ok(Num(Some(v as f64)))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Num, E> {
                Ok(Num(Some(v as f64)))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Num, E> {
                Ok(Num(Some(v)))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Num, E> {
                Ok(Num(None))
            }
            fn visit_str<E>(self, _: &str) -> Result<Num, E> {
                Ok(Num(None))
            }
            fn visit_unit<E>(self) -> Result<Num, E> {
                Ok(Num(None))
            }
            containers_give!(Num(None));
        }
        d.deserialize_any(V)
    }
}

/// A `center`: three finite numbers, else absent.
pub(super) struct Center(pub(super) Option<[f64; 3]>);

impl<'de> Deserialize<'de> for Center {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Center;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("[u, v, z]")
            }
            scalars_give!(Center(None));
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Center, A::Error> {
                let mut c = [0.0; 3];
                let mut n = 0;
                let mut all_numbers = true;
                while let Some(Num(x)) = seq.next_element::<Num>()? {
                    match x {
                        Some(x) if n < 3 => c[n] = x,
                        Some(_) => {}
                        None => all_numbers = false,
                    }
                    n += 1;
                }
                let ok = n == 3 && all_numbers && c.iter().all(|x| x.is_finite());
                Ok(Center(ok.then_some(c)))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Center, A::Error> {
                CheckedVisitor.visit_map(map)?;
                Ok(Center(None))
            }
        }
        d.deserialize_any(V)
    }
}

/// A record read from a JSON object's fields.
pub(super) trait FromObject<'de>: Sized {
    fn from_object<A: MapAccess<'de>>(map: A) -> Result<Self, A::Error>;
}

/// A value that is kept if it is a JSON object, and dropped (after being checked) otherwise.
pub(super) struct ObjectOr<T>(pub(super) Option<T>);

impl<'de, T: FromObject<'de>> Deserialize<'de> for ObjectOr<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: FromObject<'de>> Visitor<'de> for V<T> {
            type Value = ObjectOr<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object")
            }
            scalars_give!(ObjectOr(None));
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<ObjectOr<T>, A::Error> {
                CheckedVisitor.visit_seq(seq)?;
                Ok(ObjectOr(None))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ObjectOr<T>, A::Error> {
                Ok(ObjectOr(Some(T::from_object(map)?)))
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

/// A list field: `Some` (its object elements) only for a JSON array.
pub(super) struct ListOf<T>(pub(super) Option<Vec<T>>);

impl<'de, T: FromObject<'de>> Deserialize<'de> for ListOf<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: FromObject<'de>> Visitor<'de> for V<T> {
            type Value = ListOf<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an array")
            }
            scalars_give!(ListOf(None));
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ListOf<T>, A::Error> {
                let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(4));
                while let Some(ObjectOr(x)) = seq.next_element::<ObjectOr<T>>()? {
                    out.extend(x);
                }
                Ok(ListOf(Some(out)))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ListOf<T>, A::Error> {
                CheckedVisitor.visit_map(map)?;
                Ok(ListOf(None))
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

impl<T> ListOf<T> {
    pub(super) fn or_empty(self) -> Vec<T> {
        self.0.unwrap_or_default()
    }
}
