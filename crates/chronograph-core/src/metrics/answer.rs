//! The answer score (the leaderboard number) (docs/metrics.md § The answer score): the
//! multiple-choice cascade and grounding by distance to the target box.

use super::text::{choice_key, choice_tokens};
use crate::domain::{CoordMode, Letter, Target};
use regex::Regex;
use serde_json::Value;
use std::sync::LazyLock;

/// The answer score of one item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnswerScore {
    pub score: f64,
    pub parsed: bool,
}

impl AnswerScore {
    pub const UNPARSED: AnswerScore = AnswerScore {
        score: 0.0,
        parsed: false,
    };
}

/// A multiple-choice item's choices, with the keys the cascade compares, computed once.
#[derive(Clone, Debug, PartialEq)]
pub struct Choices {
    keys: [String; 4],
    tokens: [Vec<String>; 4],
}

impl Choices {
    pub fn new(choices: &[String; 4]) -> Self {
        Choices {
            keys: choices.each_ref().map(|c| choice_key(c)),
            tokens: choices.each_ref().map(|c| choice_tokens(c)),
        }
    }
}

static RULE2_UPPER: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"^[\(\[]?([A-D])[\)\]]?([.:)]|\s|$)").expect("rule 2"));
static RULE2_LOWER: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"^[\(\[]?([a-d])[\)\]]?\.?$").expect("rule 2, lower case"));
static RULE3: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"(?i-u:answer|choice|option)\s*(?i-u:is)?\s*[:=]?\s*[\(\[]?([A-D])(?-u:\b)")
        .expect("rule 3")
});
static NUMBER: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?").expect("number")
});

fn letter_of(s: &str) -> Option<Letter> {
    s.chars()
        .next()
        .and_then(|c| Letter::from_char(c.to_ascii_uppercase()))
}

/// The one choice whose (non-empty) key satisfies `pred`, if exactly one does.
fn unique_choice(choices: &Choices, pred: impl Fn(usize) -> bool) -> Option<Letter> {
    let mut hits = (0..4).filter(|&i| !choices.keys[i].is_empty() && pred(i));
    match (hits.next(), hits.next()) {
        (Some(i), None) => Letter::from_position(i),
        _ => None,
    }
}

/// The multiple-choice cascade: the letter the answer text names, if any rule yields one.
pub fn read_choice(text: &str, choices: &Choices) -> Option<Letter> {
    let s = text
        .trim()
        .trim_matches(|c: char| c == '*' || c == '"' || c == '\'');

    // Rule 1: the text is one choice.
    let key = choice_key(s);
    if !key.is_empty()
        && let Some(letter) = unique_choice(choices, |i| choices.keys[i] == key)
    {
        return Some(letter);
    }
    // Rule 2: the text starts with a letter.
    if let Some(caps) = RULE2_UPPER.captures(s).or_else(|| RULE2_LOWER.captures(s)) {
        return letter_of(&caps[1]);
    }
    // Rule 3: the last "answer is X".
    if let Some(caps) = RULE3.captures_iter(s).last() {
        return letter_of(&caps[1]);
    }
    // Rule 4: exactly one distinct letter token.
    let stripped: String = s
        .chars()
        .map(|c| {
            if ".()[],:;!*#{}\"'".contains(c) {
                ' '
            } else {
                c
            }
        })
        .collect();
    let mut letters: Vec<Letter> = stripped
        .split_whitespace()
        .filter_map(|t| match t {
            "A" | "B" | "C" | "D" => letter_of(t),
            _ => None,
        })
        .collect();
    letters.dedup();
    letters.sort_by_key(|l| l.position());
    letters.dedup();
    if let [letter] = letters.as_slice() {
        return Some(*letter);
    }
    // Rule 5: exactly one choice's tokens occur as a contiguous run.
    let toks = choice_tokens(s);
    unique_choice(choices, |i| {
        let run = &choices.tokens[i];
        toks.windows(run.len()).any(|w| w == run.as_slice())
    })
}

/// The answer score of a multiple-choice item from its answer text.
pub fn score_choice(text: &str, choices: &Choices, answer: Letter) -> AnswerScore {
    match read_choice(text, choices) {
        Some(letter) => AnswerScore {
            score: if letter == answer { 1.0 } else { 0.0 },
            parsed: true,
        },
        None => AnswerScore::UNPARSED,
    }
}

/// The numbers of an answer text, in order (`1e999` reads as infinity).
pub fn numbers(text: &str) -> Vec<f64> {
    NUMBER
        .find_iter(text)
        .map(|m| m.as_str().parse::<f64>().unwrap_or(f64::NAN))
        .collect()
}

/// What a grounding answer gives: numbers read from text, or a structured array.
pub fn structured_numbers(answer: &Value) -> Option<Vec<f64>> {
    match answer {
        Value::String(s) => Some(numbers(super::completion::bounded_answer(s))),
        Value::Array(items) => items.iter().map(Value::as_f64).collect(),
        _ => None,
    }
}

/// Distance from a point to a box, 0 inside: per axis `max(min - p, 0, p - max)`.
pub fn box_distance(point: &[f64], min: &[f64], max: &[f64]) -> f64 {
    let mut sum = 0.0;
    for ((&p, &lo), &hi) in point.iter().zip(min).zip(max) {
        let d = (lo - p).max(0.0).max(p - hi);
        sum += d * d;
    }
    sum.sqrt()
}

/// The answer score of a grounding item from the numbers of its answer.
pub fn score_grounding(
    nums: &[f64],
    target: &Target,
    coord_mode: CoordMode,
    image_size: Option<[u32; 2]>,
    alpha_2d: f64,
    alpha_3d: f64,
) -> AnswerScore {
    let finite = |xs: &[f64]| xs.iter().all(|x| x.is_finite());
    let (distance, alpha) = match target {
        Target::Box2d { min, max } => {
            let (u, v) = match nums {
                [x1, y1, x2, y2] if finite(nums) => ((x1 + x2) / 2.0, (y1 + y2) / 2.0),
                [_, _, _, _] => return AnswerScore::UNPARSED,
                [u, v, ..] if finite(&nums[..2]) => (*u, *v),
                _ => return AnswerScore::UNPARSED,
            };
            let point = match coord_mode {
                CoordMode::Norm01 => [u, v],
                CoordMode::Rel1000 => [u / 1000.0, v / 1000.0],
                CoordMode::Pixels => match image_size {
                    Some([w, h]) if w > 0 && h > 0 => [u / f64::from(w), v / f64::from(h)],
                    _ => return AnswerScore::UNPARSED,
                },
            };
            (box_distance(&point, min, max), alpha_2d)
        }
        Target::Box3d { min, max } => match nums {
            [x, y, z, ..] if finite(&nums[..3]) => {
                (box_distance(&[*x, *y, *z], min, max), alpha_3d)
            }
            _ => return AnswerScore::UNPARSED,
        },
    };
    AnswerScore {
        score: (-alpha * distance).exp(),
        parsed: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn choices(c: [&str; 4]) -> Choices {
        Choices::new(&c.map(String::from))
    }

    fn kitchen() -> Choices {
        choices(["drawer handle", "oven knob", "cabinet door", "kettle lid"])
    }

    #[test]
    fn rule1_whole_choice_text() {
        assert_eq!(read_choice("Oven knobs", &kitchen()), Some(Letter::B));
        // Two choices with the same key: rule 1 yields nothing, and neither do the others.
        assert_eq!(
            read_choice("oven knob", &choices(["oven knobs", "Oven knob", "x", "y"])),
            None
        );
        // Rule 1 comes before rule 2: the text "B" is the choice A named "b".
        assert_eq!(
            read_choice("B", &choices(["b", "oven", "cup", "lid"])),
            Some(Letter::A)
        );
        // A choice whose key is empty is ignored.
        assert_eq!(
            read_choice("The", &choices(["the", "oven", "cup", "lid"])),
            None
        );
    }

    #[test]
    fn rule2_leading_letter() {
        let k = kitchen();
        assert_eq!(read_choice("C. cabinet", &k), Some(Letter::C));
        assert_eq!(read_choice("(D) because", &k), Some(Letter::D));
        assert_eq!(read_choice("[A]", &k), Some(Letter::A));
        assert_eq!(read_choice("a", &k), Some(Letter::A));
        assert_eq!(read_choice("(c).", &k), Some(Letter::C));
        assert_eq!(read_choice("a,", &k), None);
        // `$` is the end of the text, never before a final line break.
        assert_eq!(read_choice("b\n*", &k), None);
        // Trimming: white space, then the quote and star runs.
        assert_eq!(read_choice(" \"**A**\" ", &k), Some(Letter::A));
        assert_eq!(read_choice("\u{a0}A\u{3000}", &k), Some(Letter::A));
        assert_eq!(read_choice("\u{1c}A", &k), None);
        assert_eq!(read_choice("B\u{1d}see above", &k), None);
    }

    #[test]
    fn rule3_last_answer_phrase() {
        let k = kitchen();
        assert_eq!(
            read_choice("answer: B ... no, the answer is (A)", &k),
            Some(Letter::A)
        );
        assert_eq!(read_choice("ANSWER Is: (C), not D", &k), Some(Letter::C));
        assert_eq!(read_choice("the answer is B\u{e9}", &k), Some(Letter::B));
        assert_eq!(
            read_choice("my answer\u{205f}is\u{2000}B, not C or D", &k),
            Some(Letter::B)
        );
        assert_eq!(read_choice("my answer\u{1f}B, not C or D", &k), None);
        assert_eq!(read_choice("AN\u{17f}WER: C, not D", &k), None);
        assert_eq!(read_choice("answer \u{130}s D, not C", &k), None);
        assert_eq!(read_choice("option=D", &k), Some(Letter::D));
    }

    #[test]
    fn rule4_single_letter_token() {
        let k = kitchen();
        assert_eq!(read_choice("I think it's B!", &k), Some(Letter::B));
        assert_eq!(read_choice("B or maybe B", &k), Some(Letter::B));
        assert_eq!(read_choice("maybe B or C", &k), None);
        assert_eq!(read_choice("hmm\u{1c}A", &k), None);
    }

    #[test]
    fn rule5_contiguous_run() {
        assert_eq!(
            read_choice(
                "I pick 3 cups please",
                &choices(["1 cup", "2 cups", "3 cups", "4 cups"])
            ),
            Some(Letter::C)
        );
        assert_eq!(
            read_choice(
                "the oven knob",
                &choices(["oven", "oven knob x", "knob", "lid"])
            ),
            None
        );
        assert_eq!(
            read_choice("something else", &choices(["the", "oven", "cup", "lid"])),
            None
        );
        assert_eq!(
            read_choice("Handle2", &choices(["handle1", "handle2", "knob", "lid"])),
            Some(Letter::B)
        );
    }

    #[test]
    fn grounding_inside_outside_box_and_modes() {
        let b2 = Target::Box2d {
            min: [0.4, 0.4],
            max: [0.6, 0.55],
        };
        let g = |nums: &[f64], mode| score_grounding(nums, &b2, mode, Some([1920, 1080]), 8.0, 5.0);
        assert_eq!(g(&[0.5, 0.5], CoordMode::Norm01).score, 1.0);
        let outside = g(&[0.9, 0.1], CoordMode::Norm01);
        let d = (0.3f64 * 0.3 + 0.3 * 0.3).sqrt();
        assert!((outside.score - (-8.0 * d).exp()).abs() < 1e-15);
        // Exactly four numbers are a box whose centre is the point.
        assert_eq!(g(&[0.4, 0.4, 0.6, 0.6], CoordMode::Norm01).score, 1.0);
        assert_eq!(g(&[500.0, 500.0], CoordMode::Rel1000).score, 1.0);
        assert_eq!(g(&[960.0, 540.0], CoordMode::Pixels).score, 1.0);
        assert!(!score_grounding(&[960.0, 540.0], &b2, CoordMode::Pixels, None, 8.0, 5.0).parsed);
        assert!(!g(&[0.5], CoordMode::Norm01).parsed);
        // A non-finite number matters only where it is used.
        assert!(g(&[0.5, 0.5, f64::INFINITY], CoordMode::Norm01).parsed);
        assert!(!g(&[0.5, 0.5, f64::INFINITY, 1.0], CoordMode::Norm01).parsed);
        let b3 = Target::Box3d {
            min: [0.0, 0.0, 1.0],
            max: [0.2, 0.2, 1.2],
        };
        let s = score_grounding(&[0.1, 0.1, 1.5], &b3, CoordMode::Pixels, None, 8.0, 5.0);
        assert!((s.score - (-5.0f64 * 0.30000000000000004).exp()).abs() < 1e-12);
        assert!(!score_grounding(&[0.1, 0.1], &b3, CoordMode::Norm01, None, 8.0, 5.0).parsed);
    }

    #[test]
    fn numbers_are_ascii() {
        assert_eq!(numbers("x 0.1 .5 -3e2 and 7."), vec![0.1, 0.5, -300.0, 7.0]);
        assert_eq!(numbers("\u{660}.\u{669} 0.5"), vec![0.5]);
        assert!(numbers("\u{ff10}.\u{ff15}").is_empty());
        assert_eq!(numbers("1e999"), vec![f64::INFINITY]);
        assert_eq!(structured_numbers(&serde_json::json!([0.1, true])), None);
        assert_eq!(
            structured_numbers(&serde_json::json!("(0.7, 0.5)")),
            Some(vec![0.7, 0.5])
        );
    }
}
