//! Finding the completion inside an OpenRLHF reward query. The remote reward protocol sends
//! `query[i]`, the text decoded from the token ids (prompt then completion), next to
//! `prompts[i]`, the prompt as the dataset had it; only the completion may be scored, because
//! the prompt holds the reply skeleton (`<answer>X</answer>`) itself. The query rarely starts
//! with the prompt verbatim: vision processors expand each image placeholder into a run of
//! pad tokens, long prompts are cut from the left, a BOS token may be added or dropped and the
//! end-of-turn tokens follow the completion. [`locate_completion`] tries four rules, from the
//! strictest to the loosest, and gives up (`None`) rather than return prompt text. Pure, `std`
//! only, linear in the lengths of the texts.

/// Placeholder tokens that processors expand into a run of copies of themselves (Qwen2-VL,
/// LLaVA, Llama 3.2 Vision, Phi-3 Vision, Gemma 3, MiniCPM); a run counts as one unit.
const PLACEHOLDERS: &[&str] = &[
    "<|image_pad|>",
    "<|video_pad|>",
    "<image>",
    "<video>",
    "<|image|>",
    "<|placeholder|>",
    "<image_soft_token>",
    "<|IMAGE_PLACEHOLDER|>",
];

/// Tokens a tokenizer may put before the text (or a dataset may keep in its prompt).
const BOS_TOKENS: &[&str] = &[
    "<s>",
    "<|begin_of_text|>",
    "<|endoftext|>",
    "<bos>",
    "<|startoftext|>",
    "<｜begin▁of▁sentence｜>",
];

/// End-of-turn, eos and padding tokens that may trail the completion.
const END_TOKENS: &[&str] = &[
    "<|im_end|>",
    "<|endoftext|>",
    "<|eot_id|>",
    "<|eom_id|>",
    "<|end_of_text|>",
    "<|finetune_right_pad_id|>",
    "</s>",
    "<end_of_turn>",
    "<eos>",
    "<|end|>",
    "<|endofturn|>",
    "<pad>",
    "<|pad|>",
    "[PAD]",
    "<｜end▁of▁sentence｜>",
];

/// The fewest collapsed characters a left-truncated prompt must share with the start of the
/// query (or the whole prompt, if shorter): a few characters in common happen by chance.
pub const MIN_OVERLAP: usize = 32;

/// Which rule found the completion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// The query starts with the prompt exactly.
    Prefix,
    /// The query starts with the prompt once placeholder runs (and a BOS) are set aside.
    Expanded,
    /// The query starts partway into the prompt (OpenRLHF cut it from the left).
    Truncated,
    /// The prompt occurs inside the query, after text it lacks (a system prefix).
    Contained,
}

impl Rule {
    /// The rule's name, for logs and metrics.
    pub fn as_str(self) -> &'static str {
        match self {
            Rule::Prefix => "prefix",
            Rule::Expanded => "expanded",
            Rule::Truncated => "truncated",
            Rule::Contained => "contained",
        }
    }
}

/// The completion inside `query` (a sub-slice of it, end-of-turn tokens removed), and the rule
/// that found it; `None` when no rule does (the caller then scores 0, never the query).
///
/// A prompt that is empty (or only white space and BOS tokens) gives the whole query (after
/// its own white space and BOS tokens): OpenRLHF's reward functions read the completion as
/// `query[len(prompt):]`, so a trainer that sends no prompt text means exactly that.
pub fn locate_completion<'q>(prompt: &str, query: &'q str) -> Option<(&'q str, Rule)> {
    let found = |start: usize, rule| Some((strip_end_of_turn(&query[start..]), rule));
    let p = Collapsed::new(prompt, skip_preamble(prompt));
    if p.units.is_empty() {
        return match query.strip_prefix(prompt) {
            Some(rest) => Some((strip_end_of_turn(rest), Rule::Prefix)),
            None => found(skip_preamble(query), Rule::Expanded),
        };
    }
    if let Some(rest) = query.strip_prefix(prompt) {
        return Some((strip_end_of_turn(rest), Rule::Prefix));
    }
    // Leading white space and BOS tokens are set aside on both sides: the first decoded piece
    // may have gained or lost a space, and either text may carry a BOS the other lacks.
    let q = Collapsed::new(query, skip_preamble(query));
    if q.units.starts_with(&p.units) {
        return found(q.offs[p.units.len()], Rule::Expanded);
    }
    // The query lost the start of the prompt: the longest suffix of the prompt that starts
    // the query is the part that survived (a suffix may start after a lost space as well).
    let overlap = longest_suffix_prefix(&p.units, &q.units);
    if overlap >= MIN_OVERLAP.min(p.units.len()) {
        return found(q.offs[overlap], Rule::Truncated);
    }
    find(&p.units, &q.units).and_then(|at| found(q.offs[at + p.units.len()], Rule::Contained))
}

/// `text` without the end-of-turn, eos and padding tokens (and the white space after them) at
/// its end.
pub fn strip_end_of_turn(text: &str) -> &str {
    let mut rest = text;
    // Peel tokens off the end one by one; white space is dropped only when a token precedes
    // it, so the white space before the first token of the tail stays (it is the model's).
    loop {
        let trimmed = rest.trim_end();
        match END_TOKENS.iter().find_map(|t| trimmed.strip_suffix(t)) {
            Some(shorter) => rest = shorter,
            None => return rest,
        }
    }
}

/// The byte offset after the white space and BOS tokens that open `text`.
fn skip_preamble(text: &str) -> usize {
    let mut rest = text.trim_start();
    while let Some(after) = BOS_TOKENS.iter().find_map(|t| rest.strip_prefix(t)) {
        rest = after.trim_start();
    }
    text.len() - rest.len()
}

/// A text as a sequence of units, each a `char` or a whole run of one placeholder token, with
/// the byte offset of every unit so that a position found among units maps back to the text.
struct Collapsed {
    /// A `char` as its scalar value; placeholder `i` as `PLACEHOLDER_BASE + i`, outside the
    /// range of `char`, so it never equals a character.
    units: Vec<u32>,
    /// `offs[i]` is the byte offset where unit `i` starts; `offs[units.len()]` the end.
    offs: Vec<usize>,
}

/// The first unit value above every `char`.
const PLACEHOLDER_BASE: u32 = char::MAX as u32 + 1;

impl Collapsed {
    /// `text[start..]` collapsed, offsets counted from the start of `text`.
    fn new(text: &str, start: usize) -> Self {
        let mut units = Vec::with_capacity(text.len() - start);
        let mut offs = Vec::with_capacity(text.len() - start + 1);
        let mut pos = start;
        while let Some(c) = text[pos..].chars().next() {
            offs.push(pos);
            let token = PLACEHOLDERS.iter().position(|t| text[pos..].starts_with(t));
            let Some(index) = token else {
                units.push(c as u32);
                pos += c.len_utf8();
                continue;
            };
            let token = PLACEHOLDERS[index];
            units.push(PLACEHOLDER_BASE + index as u32);
            pos += token.len();
            // Copies of the same token, touching or apart by white space only, join the run;
            // white space after the last copy is not part of it.
            loop {
                let after = text[pos..].trim_start();
                if !after.starts_with(token) {
                    break;
                }
                pos = text.len() - after.len() + token.len();
            }
        }
        offs.push(pos);
        Collapsed { units, offs }
    }
}

/// The KMP failure function: `fail[i]` is the length of the longest proper border of
/// `pattern[..=i]`.
fn failure(pattern: &[u32]) -> Vec<usize> {
    let mut fail = vec![0; pattern.len()];
    let mut k = 0;
    for i in 1..pattern.len() {
        while k > 0 && pattern[i] != pattern[k] {
            k = fail[k - 1];
        }
        if pattern[i] == pattern[k] {
            k += 1;
        }
        fail[i] = k;
    }
    fail
}

/// The length of the longest suffix of `text` that is a prefix of `pattern`: KMP with
/// `pattern` run over all of `text`, the state at the end is the answer. Linear.
fn longest_suffix_prefix(text: &[u32], pattern: &[u32]) -> usize {
    let fail = failure(pattern);
    let mut k = 0;
    for &unit in text {
        // A full match cannot grow; fall back to its border before reading on.
        while k > 0 && (k == pattern.len() || pattern[k] != unit) {
            k = fail[k - 1];
        }
        if k < pattern.len() && pattern[k] == unit {
            k += 1;
        }
    }
    k
}

/// The index in `text` where `pattern` first occurs (KMP, linear); `None` for an empty pattern.
fn find(pattern: &[u32], text: &[u32]) -> Option<usize> {
    if pattern.is_empty() {
        return None;
    }
    let fail = failure(pattern);
    let mut k = 0;
    for (i, &unit) in text.iter().enumerate() {
        while k > 0 && pattern[k] != unit {
            k = fail[k - 1];
        }
        if pattern[k] == unit {
            k += 1;
            if k == pattern.len() {
                return Some(i + 1 - k);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests;
