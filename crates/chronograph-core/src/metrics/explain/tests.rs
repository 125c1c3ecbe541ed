//! The tests of the score explanations.

use super::*;
use crate::domain::{Category, Cell, Domain, Horizon, Letter, Setting, Split};

fn item(key: AnswerKey) -> ScoringItem {
    ScoringItem {
        id: "x".into(),
        sample: "s".into(),
        split: Split::Eval,
        template: "t".into(),
        cell: Cell {
            setting: Setting::Static,
            category: Category::Grounding,
        },
        domain: Domain::Human,
        horizon: Horizon::Short,
        key,
        reference: None,
        evidence: Vec::new(),
    }
}

fn output(text: &str) -> PredictionBody {
    PredictionBody::Output {
        output: text.into(),
    }
}

#[test]
fn the_scored_answer_ignores_what_the_score_ignores() {
    let choices = ["open the lid", "close the door", "push", "pull"].map(String::from);
    let mc = item(AnswerKey::Choice {
        choices: Choices::new(&choices),
        answer: Letter::from_char('A').unwrap(),
    });
    let key = |t: &str| scored_answer(&mc, &output(t), CoordMode::Norm01);
    assert_eq!(key("<answer>C</answer>"), "C");
    assert_eq!(key("<answer>c</answer>"), "C");
    assert_eq!(key("<answer> C </answer>"), "C");
    assert_eq!(key("C"), "C");
    assert_eq!(key("<answer>B</answer>"), "B");
    assert_eq!(key("no idea"), "unread");
    let grounding = item(AnswerKey::Grounding {
        target: Target::Box2d {
            min: [0.1, 0.1],
            max: [0.2, 0.2],
        },
        image_size: Some([640, 480]),
    });
    let key = |t: &str, m| scored_answer(&grounding, &output(t), m);
    assert_eq!(key("(0.5, 0.25)", CoordMode::Norm01), "p:500,250");
    assert_eq!(key("[0.4, 0.2, 0.6, 0.3]", CoordMode::Norm01), "p:500,250");
    assert_eq!(key("0.50001 0.25", CoordMode::Norm01), "p:500,250");
    assert_eq!(key("500, 250", CoordMode::Rel1000), "p:500,250");
    assert_eq!(key("320, 120", CoordMode::Pixels), "p:500,250");
    assert_eq!(key("0.6, 0.25", CoordMode::Norm01), "p:600,250");
    assert_eq!(key("0.5", CoordMode::Norm01), "unread");
}
