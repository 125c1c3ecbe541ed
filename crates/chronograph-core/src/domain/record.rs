//! The benchmark bundle's records (docs/data.md § A benchmark bundle): the benchmark header,
//! interaction samples and VQA items, in their wire shapes.

use super::trace::{Evidence, Trace};
use super::vocab::{Category, Domain, Horizon, Setting, Split};
use serde::{Deserialize, Serialize};

/// `benchmark.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchmarkInfo {
    pub id: String,
    pub name: String,
    pub version: String,
    #[serde(default)]
    pub description: String,
    pub metrics: String,
}

/// The media of a sample.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SampleMedia {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub video: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fps: Option<f64>,
    #[serde(default)]
    pub frames: Vec<String>,
}

/// One interaction sample: a video or trajectory with its annotated graph G_0:T.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub id: String,
    pub split: Split,
    #[serde(default)]
    pub source: String,
    pub domain: Domain,
    #[serde(default)]
    pub scene: String,
    #[serde(default)]
    pub goal: String,
    pub horizon: Horizon,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub media: Option<SampleMedia>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub graph: Option<Trace>,
}

/// A multiple-choice answer letter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Letter {
    A,
    B,
    C,
    D,
}

impl Letter {
    pub const ALL: [Letter; 4] = [Letter::A, Letter::B, Letter::C, Letter::D];

    /// `0` for A … `3` for D.
    pub fn position(self) -> usize {
        self as usize
    }

    pub fn from_position(i: usize) -> Option<Letter> {
        Letter::ALL.get(i).copied()
    }

    /// Reads an upper-case `A`–`D`.
    pub fn from_char(c: char) -> Option<Letter> {
        match c {
            'A' => Some(Letter::A),
            'B' => Some(Letter::B),
            'C' => Some(Letter::C),
            'D' => Some(Letter::D),
            _ => None,
        }
    }

    pub fn as_char(self) -> char {
        (b'A' + self as u8) as char
    }
}

/// A grounding target: a normalized 2D box or a metric 3D box in the camera frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Target {
    Box2d { min: [f64; 2], max: [f64; 2] },
    Box3d { min: [f64; 3], max: [f64; 3] },
}

/// What the model is shown.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ItemInput {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_size: Option<[u32; 2]>,
    #[serde(default)]
    pub frames: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<String>,
}

/// The ground truth behind an item's graph scores.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trace: Option<Trace>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub evidence: Vec<Evidence>,
}

/// One VQA item, multiple choice (`choices` + `answer`) or grounding (`target`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Item {
    pub id: String,
    pub sample: String,
    pub setting: Setting,
    pub category: Category,
    #[serde(default)]
    pub template: String,
    pub question: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub choices: Option<[String; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub answer: Option<Letter>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<Target>,
    #[serde(default)]
    pub input: ItemInput,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<Reference>,
}

impl Item {
    /// Whether the item is a grounding item (scored by distance) rather than multiple choice.
    pub fn is_grounding(&self) -> bool {
        self.category == Category::Grounding
    }
}

/// An item with what it inherits from its sample (docs/data.md § A benchmark bundle: split, domain,
/// horizon).
#[derive(Clone, Debug, PartialEq)]
pub struct BenchItem {
    pub item: Item,
    pub split: Split,
    pub domain: Domain,
    pub horizon: Horizon,
}
