//! The tests of the prompt protocol: rendered prompts, media names and hidden media paths.

use super::*;
use crate::domain::{Category, ItemInput};

fn item(setting: Setting, category: Category) -> Item {
    Item {
        id: "it1".into(),
        sample: "s1".into(),
        setting,
        category,
        template: String::new(),
        question: "Which part should be acted on next?".into(),
        choices: (category != Category::Grounding).then(|| {
            [
                "drawer handle".into(),
                "oven knob".into(),
                "cabinet door".into(),
                "kettle lid".into(),
            ]
        }),
        answer: None,
        target: None,
        input: ItemInput {
            image: Some("media/s1/017.png".into()),
            image_size: Some([320, 240]),
            frames: vec!["media/s1/000.png".into(), "media/s1/001.png".into()],
            goal: Some("retrieve the kettle".into()),
        },
        reference: None,
    }
}

fn cx(dims: Option<Dims>) -> Context<'static> {
    Context {
        domain: Domain::Human,
        dims,
        fps: None,
        media_url: &|p| format!("/m/{p}"),
    }
}

#[test]
fn media_names_say_nothing_of_the_path_but_its_type() {
    let digest = "ab".repeat(32);
    let name = super::media_name(&digest, "media/s0001/000013.PNG");
    assert_eq!(name, format!("{}.png", "ab".repeat(16)));
    assert!(super::media_name(&digest, "media/s1/frame").ends_with(".bin"));
    assert!(super::media_name(&digest, "media/s1/.hidden").ends_with(".bin"));
    assert!(super::media_name(&digest, "media/a.b/c").ends_with(".bin"));
}

#[test]
fn evaluation_paths_are_replaced_by_names() {
    let mut item = serde_json::json!({"input": {"frames": ["media/s1/000.png", "media/s1/001.png"], "image": ""}});
    super::hide_media_paths(&mut item, &|p| {
        (p == "media/s1/000.png").then(|| "n0.png".into())
    });
    assert_eq!(item["input"]["frames"], serde_json::json!(["n0.png", ""]));
    assert_eq!(item["input"]["image"], "");
}

#[test]
fn media_follow_the_setting() {
    let u = render(
        &item(Setting::Understanding, Category::Action),
        Style::Direct,
        CoordMode::Norm01,
        cx(None),
    );
    assert_eq!(u.media.len(), 2);
    assert!(u.media.iter().all(|m| m.kind == "frame"));
    assert!(u.text.contains("2 frames"), "{}", u.text);
    let s = render(
        &item(Setting::Static, Category::Affordance),
        Style::Direct,
        CoordMode::Norm01,
        cx(None),
    );
    assert_eq!(s.media.len(), 1);
    assert_eq!(s.media[0].kind, "image");
    assert_eq!(s.media[0].url, "/m/media/s1/017.png");
}

#[test]
fn every_style_lists_the_choices_and_ends_with_its_skeleton() {
    for style in Style::ALL {
        let p = render(
            &item(Setting::History, Category::Affordance),
            style,
            CoordMode::Norm01,
            cx(None),
        );
        assert!(
            p.text.contains("\nA. drawer handle\nB. oven knob\n"),
            "{}",
            p.text
        );
        assert!(p.text.contains("Goal: retrieve the kettle"));
        assert!(p.text.ends_with("<answer>X</answer>"), "{}", p.text);
        assert_eq!(p.text.contains("<graph>"), style == Style::Graph);
        assert_eq!(p.text.contains("<think>"), style == Style::Think);
    }
}

#[test]
fn grounding_names_the_convention() {
    let g = item(Setting::Static, Category::Grounding);
    let p = render(&g, Style::Direct, CoordMode::Pixels, cx(Some(Dims::Two)));
    assert!(p.text.contains("320x240"), "{}", p.text);
    assert!(p.text.ends_with("<answer>[x, y]</answer>"));
    let p = render(&g, Style::Direct, CoordMode::Norm01, cx(Some(Dims::Three)));
    assert!(p.text.contains("metres"), "{}", p.text);
    assert!(p.text.ends_with("<answer>[x, y, z]</answer>"));
}

#[test]
fn styles_parse() {
    assert_eq!("graph".parse::<Style>(), Ok(Style::Graph));
    assert!(
        "cot"
            .parse::<Style>()
            .unwrap_err()
            .contains("direct, think, graph or blind")
    );
    assert_eq!("blind".parse::<Style>(), Ok(Style::Blind));
}

#[test]
fn the_frame_rate_is_the_samples() {
    let u = item(Setting::Understanding, Category::Action);
    let text = |fps| {
        let cx = Context { fps, ..cx(None) };
        render(&u, Style::Direct, CoordMode::Norm01, cx).text
    };
    assert!(text(None).contains("sampled uniformly at 4 frames per second"));
    assert!(text(Some(4.0)).contains("at 4 frames per second"));
    assert!(text(Some(2.5)).contains("at 2.5 frames per second"));
    assert!(text(Some(29.97)).contains("at 29.97 frames per second"));
    assert!(text(Some(f64::NAN)).contains("at 4 frames per second"));
    assert_eq!(fps_text(Some(1.0 / 3.0)), "0.333");
    assert_eq!(fps_text(Some(0.0004)), "4e-4");
    assert_eq!(fps_text(Some(1e300)), "1e300");
    assert!(text(Some(1.0)).contains("at 1 frame per second"));
}

#[test]
fn blind_shows_nothing_and_says_so() {
    for setting in [Setting::Understanding, Setting::History, Setting::Static] {
        let it = item(setting, Category::Affordance);
        let p = render(&it, Style::Blind, CoordMode::Norm01, cx(None));
        assert!(p.media.is_empty(), "{setting:?}");
        assert!(
            p.text.contains("not shown: answer from the question alone"),
            "{}",
            p.text
        );
        assert!(!p.text.contains("You are shown"), "{}", p.text);
        let direct = render(&it, Style::Direct, CoordMode::Norm01, cx(None));
        // Past the first paragraph, the direct prompt word for word.
        let rest = |t: &str| t.split_once("\n\n").unwrap().1.to_owned();
        assert_eq!(rest(&p.text), rest(&direct.text));
    }
    let u = render(
        &item(Setting::Understanding, Category::Action),
        Style::Blind,
        CoordMode::Norm01,
        cx(None),
    );
    assert!(
        u.text
            .starts_with("The question is about 2 frames of an egocentric video"),
        "{}",
        u.text
    );
}
