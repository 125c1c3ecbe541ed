//! The tests of the prompt queries.

use super::*;

const COMPLETION: &str = r#"<graph>{"states":[]}</graph><evidence>[]</evidence><answer>B</answer>"#;
const PAD: &str = "<|image_pad|>";
const SYSTEM: &str = "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n";

/// A Qwen2-VL chat-template prompt with one image and the reply skeleton in it.
fn qwen_prompt() -> String {
    let user = "<|im_start|>user\n<|vision_start|><|image_pad|><|vision_end|>\
                Which part should the robot act on next to open the bottom drawer?\n\
                A. the drawer handle\nB. the kettle\nC. the stove knob\nD. the light switch\n\
                Reply with <graph>…</graph><evidence>…</evidence><answer>X</answer>, \
                where X is the letter.<|im_end|>\n<|im_start|>assistant\n";
    format!("{SYSTEM}{user}")
}

/// Asserts that the locator finds exactly `COMPLETION` by `rule`, and no prompt text.
fn check(prompt: &str, query: &str, rule: Rule) {
    let got = locate_completion(prompt, query);
    assert_eq!(got, Some((COMPLETION, rule)), "query: {query:?}");
    assert!(!got.unwrap().0.contains("X</answer>"));
}

#[test]
fn exact_prefix() {
    let p = qwen_prompt();
    check(&p, &format!("{p}{COMPLETION}"), Rule::Prefix);
    assert_eq!(Rule::Prefix.as_str(), "prefix");
    assert_eq!(Rule::Contained.as_str(), "contained");
}

#[test]
fn qwen_pads_expanded() {
    let p = qwen_prompt();
    let q = p.replace(PAD, &PAD.repeat(99)) + COMPLETION + "<|im_end|>";
    check(&p, &q, Rule::Expanded);
}

#[test]
fn llava_image_expanded() {
    let p = "USER: <image>\nWhich choice? A. x B. y\nReply <answer>X</answer>. ASSISTANT:";
    let q = p.replace("<image>", &"<image>".repeat(576)) + COMPLETION + "</s>";
    check(p, &q, Rule::Expanded);
    // Some tokenizers decode the copies apart by spaces.
    let spaced = p.replace("<image>", &["<image>"; 576].join(" ")) + COMPLETION;
    check(p, &spaced, Rule::Expanded);
}

#[test]
fn two_media_expanded_differently() {
    let video = "<|video_pad|>";
    let p = qwen_prompt().replace(PAD, &format!("{PAD}<|vision_end|><|vision_start|>{video}"));
    let q = p
        .replacen(PAD, &PAD.repeat(64), 1)
        .replacen(video, &video.repeat(310), 1);
    check(&p, &(q + COMPLETION + "<|im_end|>\n"), Rule::Expanded);
}

#[test]
fn bos_added_or_dropped() {
    let p = qwen_prompt();
    let expanded = p.replace(PAD, &PAD.repeat(99));
    let cases = [
        (p.clone(), format!("<|endoftext|>{expanded}{COMPLETION}")),
        (format!("<s> {p}"), format!("{expanded}{COMPLETION}")),
        (p.clone(), format!("<|begin_of_text|>{p}{COMPLETION}")),
    ];
    for (prompt, query) in cases {
        check(&prompt, &query, Rule::Expanded);
    }
}

#[test]
fn truncated_from_the_left() {
    let p = qwen_prompt();
    let expanded = p.replace(PAD, &PAD.repeat(99));
    // Inside the pad run, at a word, and at a word whose leading space was lost.
    let mid_pads = expanded.find(PAD).unwrap() + 40 * PAD.len();
    let at_word = expanded.find("Which part").unwrap();
    let lost_space = expanded.find(" the kettle").unwrap() + 1;
    for cut in [mid_pads, at_word, lost_space] {
        let q = format!("{}{COMPLETION}<|im_end|>", &expanded[cut..]);
        check(&p, &q, Rule::Truncated);
    }
    // A space gained by the first decoded piece.
    let gained = format!(" {}{COMPLETION}", &expanded[at_word..]);
    check(&p, &gained, Rule::Truncated);
}

#[test]
fn every_cut_with_enough_overlap() {
    let p = qwen_prompt();
    // Cuts fall at token boundaries: never inside a placeholder token.
    let pad_at = p.find(PAD).unwrap();
    let mut tried = 0;
    for (k, _) in p.char_indices().skip(1) {
        let rest = &p[k..];
        let overlap = Collapsed::new(rest, skip_preamble(rest)).units.len();
        if (pad_at + 1..pad_at + PAD.len()).contains(&k) || overlap < MIN_OVERLAP {
            continue;
        }
        let q = rest.replace(PAD, &PAD.repeat(99)) + COMPLETION + "<|im_end|>";
        check(&p, &q, Rule::Truncated);
        tried += 1;
    }
    assert!(tried > 300, "{tried}");
}

#[test]
fn too_short_an_overlap_is_no_match() {
    let p = qwen_prompt();
    let q = format!("assistant\n{COMPLETION}");
    assert_eq!(locate_completion(&p, &q), None);
}

#[test]
fn end_of_turn_tokens_removed() {
    let p = qwen_prompt();
    let tails = [
        "<|im_end|>",
        "<|im_end|>\n",
        "<|endoftext|><|endoftext|>",
        "</s>",
        "<|eot_id|>",
        "<pad><pad><pad>",
        "<|im_end|>\n\n",
    ];
    for tail in tails {
        check(&p, &format!("{p}{COMPLETION}{tail}"), Rule::Prefix);
    }
    assert_eq!(strip_end_of_turn("a \n<|im_end|>\n<pad> "), "a \n");
    assert_eq!(strip_end_of_turn("a \n"), "a \n");
    assert_eq!(strip_end_of_turn("a</s> mid</s>"), "a</s> mid");
    assert_eq!(strip_end_of_turn("<eos>"), "");
}

#[test]
fn system_prefix_is_contained() {
    let p = qwen_prompt().replace(SYSTEM, "");
    let q = format!("<|im_start|>system\nBe brief.<|im_end|>\n{p}{COMPLETION}<|im_end|>");
    check(&p, &q, Rule::Contained);
}

#[test]
fn unrelated_is_none_and_an_empty_prompt_is_the_whole_query() {
    let p = qwen_prompt();
    let unrelated = "<|im_start|>user\nWhat is two plus two?<|im_end|>\n<answer>4</answer>";
    assert_eq!(locate_completion(&p, unrelated), None);
    assert_eq!(locate_completion(&p, ""), None);
    // An empty prompt (or one of white space and BOS tokens only): the whole query, as
    // OpenRLHF's `query[len(prompt):]` reads it.
    assert_eq!(
        locate_completion("", &format!("{COMPLETION}<|im_end|>")),
        Some((COMPLETION, Rule::Prefix))
    );
    assert_eq!(locate_completion("", ""), Some(("", Rule::Prefix)));
    assert_eq!(
        locate_completion(" <s> ", &format!("<s>{COMPLETION}")),
        Some((COMPLETION, Rule::Expanded))
    );
    // A query shorter than the prompt, and a query that is only the prompt.
    assert_eq!(locate_completion(&p, &p[..10]), None);
    assert_eq!(locate_completion(&p, &p), Some(("", Rule::Prefix)));
}

#[test]
fn non_ascii_text() {
    let p = "<|im_start|>user\n<|vision_start|><|image_pad|><|vision_end|>\
             机器人下一步应该操作哪个部件？🤖A. 把手 B. 水壶\n回答 <answer>X</answer><|im_end|>\n<|im_start|>assistant\n";
    let q = p.replace(PAD, &PAD.repeat(7)) + COMPLETION + "<|im_end|>";
    check(p, &q, Rule::Expanded);
    let cut = q.find("应该").unwrap();
    check(p, &q[cut..], Rule::Truncated);
    let done = "答案是 <answer>B</answer> 😀";
    let q = format!("{p}{done}</s>");
    assert_eq!(locate_completion(p, &q), Some((done, Rule::Prefix)));
}
