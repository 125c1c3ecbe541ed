//! The model a submission is for: the one typed shape it has in requests, in the store, in
//! replies and in the OpenAPI schema, with the length limits every leaderboard read relies on.

use serde::{Deserialize, Serialize};

/// The model a submission is for.
///
/// The fields are declared in alphabetical order on purpose: submissions stored before the model
/// was typed hold it as a JSON object with sorted keys (serde_json's map), and this order
/// serializes to the same bytes, so replies and exports read the same as they did.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    /// The model this one was fine-tuned from (run conditions, docs/server.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 128)]
    pub base_model: Option<String>,
    /// A link to the code that produced the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 512)]
    pub code_url: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 2000)]
    pub description: Option<String>,
    /// How frames were given to the model, e.g. `protocol` (the items' own frames) or
    /// `8 frames, 2 fps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 64)]
    pub frames_protocol: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 32)]
    pub kind: Option<String>,
    #[schema(min_length = 1, max_length = 128)]
    pub name: String,
    /// Anything else about the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 2000)]
    pub notes: Option<String>,
    /// A link to the paper that reports the model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 512)]
    pub paper_url: Option<String>,
    /// The parameter count as the team writes it, e.g. `7B`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 32)]
    pub params: Option<String>,
    /// The prompt style the completions answer: `direct`, `think` or `graph` (the protocol's
    /// styles, the rows of the paper's Table 3), or a team's own name for its prompt.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 32)]
    pub prompt_style: Option<String>,
    /// The version of the prompt, e.g. the protocol version the prompts were fetched at.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 32)]
    pub prompt_version: Option<String>,
    /// The reasoning effort or thinking budget the model was run with, e.g. `high`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 32)]
    pub reasoning_effort: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 512)]
    pub url: Option<String>,
}

impl ModelInfo {
    /// The longest text of `name`, in characters.
    pub const NAME_LIMIT: usize = 128;

    /// The longest text of each field, in characters: every leaderboard read carries them.
    pub const LIMITS: [(&'static str, usize); 13] = [
        ("name", Self::NAME_LIMIT),
        ("params", 32),
        ("kind", 32),
        ("url", 512),
        ("description", 2000),
        ("base_model", Self::NAME_LIMIT),
        ("code_url", 512),
        ("frames_protocol", 64),
        ("notes", 2000),
        ("paper_url", 512),
        ("prompt_style", 32),
        ("prompt_version", 32),
        ("reasoning_effort", 32),
    ];

    /// The fields that may hold line breaks and tabs.
    const MULTILINE: [&'static str; 2] = ["description", "notes"];

    /// What is wrong with it, as `(field, problem)`: an empty name, every field over its limit
    /// (with the limit), and every field holding a character it may not (`text_problem`).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let ModelInfo {
            base_model,
            code_url,
            description,
            frames_protocol,
            kind,
            name,
            notes,
            paper_url,
            params,
            prompt_style,
            prompt_version,
            reasoning_effort,
            url,
        } = self;
        let mut out = Vec::new();
        if let Some(p) = Self::name_problem(name) {
            out.push(("name", p));
        }
        let others = [
            params.as_ref(),
            kind.as_ref(),
            url.as_ref(),
            description.as_ref(),
            base_model.as_ref(),
            code_url.as_ref(),
            frames_protocol.as_ref(),
            notes.as_ref(),
            paper_url.as_ref(),
            prompt_style.as_ref(),
            prompt_version.as_ref(),
            reasoning_effort.as_ref(),
        ];
        for ((field, max), value) in Self::LIMITS[1..].iter().zip(others) {
            let multiline = Self::MULTILINE.contains(field);
            if let Some(p) = value.and_then(|v| text_problem(v, *max, multiline)) {
                out.push((*field, p));
            }
        }
        out
    }

    /// What is wrong with a model name, if anything: empty, too long, or holding a character
    /// it may not. A change of name (`PATCH`) is checked by this rule too.
    pub fn name_problem(name: &str) -> Option<String> {
        if name.trim().is_empty() {
            return Some("must not be empty".to_string());
        }
        // `m-A ` would be a board row of its own beside `m-A`, reading the same, and a
        // second entry of what a reader takes for one model.
        text_problem(name, Self::NAME_LIMIT, false).or_else(|| {
            (name.trim() != name).then(|| "must not begin or end with white space".to_string())
        })
    }
}

/// What is wrong with one field's text: over `max` characters, or holding a control character
/// or a bidirectional override. Model texts are printed by `chronograph leaderboard` in an
/// operator's terminal and written into CSV, Markdown and LaTeX exports, so an escape sequence
/// would reach a terminal and a newline would break a table; an override (U+202A–U+202E,
/// U+2066–U+2069) makes a name read other than it is stored. A description may hold line
/// breaks and tabs.
fn text_problem(text: &str, max: usize, multiline: bool) -> Option<String> {
    // Characters that show nothing or break a line where none is allowed: a name or a prompt
    // style holding one reads as another (`graph` with a zero-width space is no `graph`
    // filter) or breaks a table row.
    fn invisible(c: char) -> bool {
        matches!(c,
            '\u{061C}' | '\u{180E}' | '\u{200B}'..='\u{200F}' | '\u{2028}' | '\u{2029}'
            | '\u{2060}'..='\u{2064}' | '\u{FEFF}' | '\u{E0000}'..='\u{E007F}')
    }
    let count = text.chars().count();
    if count > max {
        return Some(format!("is {count} characters; at most {max}"));
    }
    let refused = |c: char| {
        (c.is_control() && !(multiline && matches!(c, '\n' | '\r' | '\t')))
            || matches!(c, '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
            || invisible(c)
    };
    text.chars()
        .enumerate()
        .find(|&(_, c)| refused(c))
        .map(|(i, c)| {
            format!(
                "holds U+{:04X} at character {}: control characters, bidirectional overrides and \
             invisible characters are refused (the text is shown in terminals and exports, and \
             filtered on)",
                c as u32,
                i + 1
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serializes_as_a_sorted_json_object_does() {
        let m = ModelInfo {
            base_model: Some("b".into()),
            code_url: Some("https://example.org/code".into()),
            description: Some("d".into()),
            frames_protocol: Some("protocol".into()),
            kind: Some("open".into()),
            name: "m".into(),
            notes: Some("n".into()),
            paper_url: Some("https://example.org/paper".into()),
            params: Some("7B".into()),
            prompt_style: Some("graph".into()),
            prompt_version: Some("1".into()),
            reasoning_effort: Some("high".into()),
            url: Some("https://example.org".into()),
        };
        let sorted: serde_json::Value = serde_json::to_value(&m).unwrap();
        assert_eq!(serde_json::to_string(&m).unwrap(), sorted.to_string());
    }

    #[test]
    fn names_every_problem() {
        let m = ModelInfo {
            name: " ".into(),
            params: Some("x".repeat(33)),
            ..ModelInfo::default()
        };
        let fields: Vec<_> = m.problems().into_iter().map(|(f, _)| f).collect();
        assert_eq!(fields, ["name", "params"]);
    }

    #[test]
    fn refuses_control_characters_and_overrides_but_lets_a_description_break_lines() {
        for name in [
            "esc\u{1b}[31mred",
            "a\nb",
            "nul\0",
            "tab\t",
            "rtl\u{202E}txt",
        ] {
            let p = ModelInfo::name_problem(name).expect(name);
            assert!(p.starts_with("holds U+"), "{p}");
        }
        assert_eq!(ModelInfo::name_problem("Qwen2.5-VL «7B» ü 模型"), None);
        for padded in [" m-A", "m-A ", "\u{3000}m-A"] {
            let p = ModelInfo::name_problem(padded).expect(padded);
            assert!(p.contains("white space"), "{p}");
        }
        for invisible in [
            "gr\u{200B}aph",
            "a\u{2028}b",
            "\u{FEFF}graph",
            "x\u{E0001}",
            "l\u{200F}r",
        ] {
            assert!(
                ModelInfo::name_problem(invisible).is_some(),
                "{invisible:?}"
            );
        }
        let m = ModelInfo {
            name: "m".into(),
            description: Some("line one\nline two\ttab".into()),
            kind: Some("k\u{7}".into()),
            ..ModelInfo::default()
        };
        let fields: Vec<_> = m.problems().into_iter().map(|(f, _)| f).collect();
        assert_eq!(fields, ["kind"]);
    }
}
