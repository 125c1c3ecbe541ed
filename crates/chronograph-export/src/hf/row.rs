//! The rows of the `hf` tables: an item's and a sample's record flattened into the item and
//! sample columns, nested values as JSON text.

use super::{text_json, to_json};
use chronograph_core::domain::{BenchItem, Item, ItemInput, Sample, SampleMedia};
use chronograph_core::protocol::{Dims, Style};
use serde_json::{Value, json};

pub(super) fn item_row(
    position: usize,
    b: &BenchItem,
    fps: Option<f64>,
    open: bool,
    path_of: &dyn Fn(&str) -> String,
) -> Vec<Value> {
    let item = &b.item;
    // Every field named, so that a new one breaks the build until the form carries it.
    let Item {
        id,
        sample,
        setting,
        category,
        template,
        question,
        choices,
        answer,
        target,
        input:
            ItemInput {
                image,
                image_size,
                frames,
                goal,
            },
        reference,
    } = item;
    let dims = target.as_ref().map(Dims::of);
    let prompt = |style| crate::prompt(b, fps, style).text;
    let or_null = |keep: bool, v: Value| if keep { v } else { Value::Null };
    vec![
        json!(position),
        json!(id),
        json!(sample),
        json!(b.split),
        json!(setting),
        json!(category),
        json!(b.domain),
        json!(b.horizon),
        json!(template),
        json!(question),
        choices.as_ref().map_or(Value::Null, to_json),
        or_null(open, answer.map_or(Value::Null, |a| json!(a))),
        or_null(open, target.as_ref().map_or(Value::Null, text_json)),
        dims.map_or(Value::Null, |d| {
            json!(match d {
                Dims::Two => 2,
                Dims::Three => 3,
            })
        }),
        image.as_deref().map_or(Value::Null, |p| json!(path_of(p))),
        image_size.map_or(Value::Null, |s| json!(s)),
        Value::Array(frames.iter().map(|p| json!(path_of(p))).collect()),
        goal.as_ref().map_or(Value::Null, |g| json!(g)),
        fps.map_or(Value::Null, |f| json!(f)),
        or_null(open, reference.as_ref().map_or(Value::Null, text_json)),
        json!(prompt(Style::Direct)),
        json!(prompt(Style::Think)),
        json!(prompt(Style::Graph)),
        json!(prompt(Style::Blind)),
    ]
}

pub(super) fn sample_row(
    position: usize,
    s: &Sample,
    open: bool,
    path_of: &dyn Fn(&str) -> String,
) -> Vec<Value> {
    let Sample {
        id,
        split,
        source,
        domain,
        scene,
        goal,
        horizon,
        media,
        graph,
    } = s;
    let (video, fps, frames) = match media {
        Some(SampleMedia { video, fps, frames }) => (video.as_deref(), *fps, &frames[..]),
        None => (None, None, &[][..]),
    };
    vec![
        json!(position),
        json!(id),
        json!(split),
        json!(source),
        json!(domain),
        json!(scene),
        // A public eval sample keeps only what the server shows of it: its goal can say what
        // an understanding item asks, its media show what happens next (an item's own `goal`
        // and `fps` columns carry what the protocol shows).
        if open { json!(goal) } else { json!("") },
        json!(horizon),
        json!(i64::from(open && media.is_some())),
        match video {
            Some(v) if open => json!(path_of(v)),
            _ => Value::Null,
        },
        if open {
            fps.map_or(Value::Null, |f| json!(f))
        } else {
            Value::Null
        },
        if open {
            Value::Array(frames.iter().map(|p| json!(path_of(p))).collect())
        } else {
            json!([])
        },
        if open {
            graph.as_ref().map_or(Value::Null, text_json)
        } else {
            Value::Null
        },
    ]
}
