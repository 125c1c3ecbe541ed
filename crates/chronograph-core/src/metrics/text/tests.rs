//! The tests of text normalization, tokens and keys, and text similarity.

use super::*;

#[test]
fn tokens_follow_every_step() {
    assert_eq!(tokens("The Drawer_Handle-2"), vec!["drawer", "handl"]);
    assert_eq!(tokens("handle2"), vec!["handl"]);
    assert_eq!(tokens("at 2.5 s"), vec!["at", "s"]);
    assert_eq!(choice_tokens("at 2.5 s"), vec!["at", "2", "5", "s"]);
    // The stop word is compared after the digits are stripped.
    assert_eq!(tokens("the2 drawer"), vec!["drawer"]);
    // NFKC folds the full-width letters; lower-casing is Unicode's.
    assert_eq!(tokens("ＫＥＴＴＬＥ"), vec!["kettl"]);
    // Non-ASCII digits are numbers, kept, and not stripped.
    assert_eq!(tokens("handle\u{0662}"), vec!["handle\u{0662}"]);
    assert_eq!(tokens("\u{0663}"), vec!["\u{0663}"]);
    // A combining mark is not a letter: it becomes a space.
    assert!(tokens("\u{0301}").is_empty());
    assert!(tokens("\u{1c}").is_empty());
    assert_eq!(key("3d printer"), "3d printer");
}

#[test]
fn ascii_takes_the_short_path_to_the_same_words() {
    let every: String = (0u8..128).map(char::from).collect();
    for s in [
        every.as_str(),
        "The Drawer_Handle-2 at 2.5 s",
        "\t\u{1c}KETTLE",
    ] {
        assert!(s.is_ascii());
        assert_eq!(spaced(s), spaced_unicode(s));
    }
}

#[test]
fn stemming_from_the_memo_is_stemming() {
    for word in ["handles", "glowing", "opened", "kettle"] {
        let fresh = STEMMER.stem(word).into_owned();
        assert_eq!(stem(word), fresh);
        assert_eq!(stem(word), fresh, "the second time, from the memo");
    }
    // Past its bound the memo starts again, and stems stay right.
    for i in 0..STEMS_HELD + 10 {
        stem(&format!("word{i}s"));
    }
    assert!(STEMS.with_borrow(|m| m.len()) <= STEMS_HELD);
    assert_eq!(stem("handles"), "handl");
}

#[test]
fn text_sim_is_token_f1_over_multisets() {
    let t = |s| Text::new(s);
    assert_eq!(text_sim(&t("oven knob"), &t("oven knob")), 1.0);
    assert_eq!(text_sim(&t("oven knob"), &t("oven")), 2.0 / 3.0);
    assert_eq!(text_sim(&t("cup cup"), &t("cup")), 2.0 / 3.0);
    assert_eq!(text_sim(&t("the"), &t("the")), 0.0);
    assert_eq!(key_match(&t("pulls"), &t("pull")), 1.0);
    assert_eq!(key_match(&t("the"), &t("a")), 0.0);
}

#[test]
fn prediction_texts_use_the_reference_vocabulary() {
    let mut lexicon = Lexicon::default();
    let reference = lexicon.intern("oven knob");
    let mut memo = TextMemo::new(&lexicon);
    assert!(Arc::ptr_eq(&memo.text("oven knob"), &reference));
    let pred = memo.text("Oven knobs glowing");
    assert_eq!(pred.key(), "oven knob glow");
    assert_eq!(text_sim(&pred, &reference), 0.8);
    // Keys compare by id: the reference's, or the memo's own for new keys.
    assert!(pred.same_key(&memo.text("oven knob glowing!")));
    assert!(!pred.same_key(&reference));
    // Tokens the reference does not hold never match, not even each other.
    let unknown = memo.text("glowing");
    assert_eq!(text_sim(&unknown, &memo.text("glowing embers")), 0.0);
    assert!(Arc::ptr_eq(&unknown, &memo.text("glowing")));
}

#[test]
fn soft_f1_edges() {
    let sim = |a: &f64, b: &f64| if a == b { 1.0 } else { 0.0 };
    assert_eq!(soft_f1::<f64, f64>(&[], &[], sim), 1.0);
    assert_eq!(soft_f1(&[1.0], &[], sim), 0.0);
    assert_eq!(soft_f1(&[1.0], &[2.0], sim), 0.0);
    // SP = 1/2, SR = 1: F1 = 2/3.
    assert!((soft_f1(&[1.0, 2.0], &[1.0], sim) - 2.0 / 3.0).abs() < 1e-15);
}
