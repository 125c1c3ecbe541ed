//! serde's messages in the words of JSON: the Rust type a value was read into means nothing to
//! a client, so it is named by the JSON shape it stands for.

/// A serde message in the words of JSON: serde names the Rust type it wanted (`expected struct
/// SubmissionMeta`), which tells a client nothing it can act on.
pub fn in_json_words(message: &str) -> String {
    static RUST_TYPE: std::sync::LazyLock<regex::Regex> = std::sync::LazyLock::new(|| {
        regex::Regex::new(r"(expected )?\b(untagged enum|tuple struct|unit struct|struct|enum) [A-Z][A-Za-z0-9_]*")
            .expect("a valid pattern")
    });
    RUST_TYPE
        .replace_all(message, |c: &regex::Captures<'_>| {
            let expected = if c.get(1).is_some() { "expected " } else { "" };
            let words = match &c[2] {
                "tuple struct" => "an array",
                "unit struct" => "null",
                "struct" => "a JSON object",
                "untagged enum" => "the accepted shapes",
                _ => "one of the accepted values",
            };
            format!("{expected}{words}")
        })
        .into_owned()
}

#[cfg(test)]
mod tests {
    #[test]
    fn serde_messages_name_no_rust_type() {
        assert_eq!(
            super::in_json_words(
                "invalid type: string \"x\", expected struct SubmissionMeta at line 1"
            ),
            "invalid type: string \"x\", expected a JSON object at line 1"
        );
        assert_eq!(
            super::in_json_words("data did not match any variant of untagged enum Body"),
            "data did not match any variant of the accepted shapes"
        );
        assert_eq!(
            super::in_json_words("invalid type: map, expected enum CoordMode"),
            "invalid type: map, expected one of the accepted values"
        );
        assert_eq!(
            super::in_json_words("missing field `split`"),
            "missing field `split`"
        );
    }
}
