//! Eval media that show another eval item's outcome (docs/data.md § Outcome frames). A
//! planning item asks what happens next from the frames up to a cut (history) or the image at
//! it (static); the sample's next frame is its outcome. The server serves every file an item
//! lists, so when another eval item lists that frame, the outcome is one request away. This
//! finds such items by path, for `import` to warn about; identical content under two paths is
//! not compared here.

use super::Bundle;
use crate::domain::{Setting, Split};
use std::collections::HashMap;

/// One eval planning item whose outcome frame another eval item lists.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutcomeLeak {
    /// The planning item.
    pub item: String,
    /// Its outcome: the sample's frame after the last one it shows.
    pub frame: String,
    /// An eval item that lists that frame.
    pub shown_by: String,
}

/// The eval planning items of `bundle` whose outcome frame another eval item lists, in item
/// order. Linear in the bundle's records and listed frames.
pub fn outcome_leaks(bundle: &Bundle) -> Vec<OutcomeLeak> {
    let eval = |split: Split| split == Split::Eval;
    // Each listed path with the first two eval items that list it.
    let mut listed: HashMap<&str, (&str, Option<&str>)> = HashMap::new();
    for b in bundle.items.iter().filter(|b| eval(b.split)) {
        let input = &b.item.input;
        let id = b.item.id.as_str();
        for path in input.frames.iter().chain(input.image.iter()) {
            if path.is_empty() {
                continue;
            }
            let entry = listed.entry(path.as_str()).or_insert((id, None));
            if entry.0 != id && entry.1.is_none() {
                entry.1 = Some(id);
            }
        }
    }
    // Each sample's frames, by path, with their positions.
    let mut frames: HashMap<&str, (&[String], HashMap<&str, usize>)> = HashMap::new();
    for s in bundle.samples.iter().filter(|s| eval(s.split)) {
        if let Some(media) = &s.media {
            let at = media
                .frames
                .iter()
                .enumerate()
                .map(|(i, f)| (f.as_str(), i))
                .collect();
            frames.insert(s.id.as_str(), (media.frames.as_slice(), at));
        }
    }
    let mut leaks = Vec::new();
    for b in bundle.items.iter().filter(|b| eval(b.split)) {
        let item = &b.item;
        let last = match item.setting {
            Setting::Understanding => continue,
            Setting::History => item.input.frames.last(),
            Setting::Static => item.input.image.as_ref(),
        };
        let (Some(last), Some((sample_frames, at))) = (last, frames.get(item.sample.as_str()))
        else {
            continue;
        };
        let Some(outcome) = at.get(last.as_str()).and_then(|i| sample_frames.get(i + 1)) else {
            continue;
        };
        // Another eval item listing it (an item that listed its own outcome would be the
        // bundle's error, not a leak to another item).
        let shown_by = listed.get(outcome.as_str()).and_then(|(first, second)| {
            if *first != item.id.as_str() {
                Some(*first)
            } else {
                *second
            }
        });
        if let Some(shown_by) = shown_by {
            leaks.push(OutcomeLeak {
                item: item.id.clone(),
                frame: outcome.clone(),
                shown_by: shown_by.to_string(),
            });
        }
    }
    leaks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{BenchItem, Domain, Horizon, Item, ItemInput, Sample, SampleMedia};

    fn item(id: &str, setting: Setting, frames: &[&str], image: Option<&str>) -> BenchItem {
        BenchItem {
            item: Item {
                id: id.into(),
                sample: "s".into(),
                setting,
                category: crate::domain::Category::Action,
                template: String::new(),
                question: "q".into(),
                choices: None,
                answer: None,
                target: None,
                input: ItemInput {
                    image: image.map(String::from),
                    image_size: None,
                    frames: frames.iter().map(|f| f.to_string()).collect(),
                    goal: None,
                },
                reference: None,
            },
            split: Split::Eval,
            domain: Domain::Human,
            horizon: Horizon::Short,
        }
    }

    #[test]
    fn a_planning_items_next_frame_listed_by_another_eval_item_is_found() {
        let sample = Sample {
            id: "s".into(),
            split: Split::Eval,
            source: String::new(),
            domain: Domain::Human,
            scene: String::new(),
            goal: String::new(),
            horizon: Horizon::Short,
            media: Some(SampleMedia {
                video: None,
                fps: None,
                frames: ["f0", "f1", "f2", "f3"].map(String::from).to_vec(),
            }),
            graph: None,
        };
        let mut bundle = Bundle {
            info: crate::domain::BenchmarkInfo {
                id: "b".into(),
                name: "b".into(),
                version: "1".into(),
                description: String::new(),
                metrics: "chronograph-v1".into(),
            },
            samples: vec![sample],
            items: vec![
                item("h1", Setting::History, &["f0", "f1"], None),
                item("st2", Setting::Static, &[], Some("f2")),
                item("u1", Setting::Understanding, &["f0", "f1"], None),
            ],
            media: Default::default(),
            root: None,
        };
        // h1's outcome f2 is st2's image; st2's outcome f3 is listed by none.
        assert_eq!(
            outcome_leaks(&bundle),
            vec![OutcomeLeak {
                item: "h1".into(),
                frame: "f2".into(),
                shown_by: "st2".into()
            }]
        );
        // The same in an open split tells nothing about eval.
        for b in &mut bundle.items {
            b.split = Split::Sft;
        }
        assert!(outcome_leaks(&bundle).is_empty());
    }
}
