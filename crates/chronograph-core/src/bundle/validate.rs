//! The rules of docs/data.md § A benchmark bundle for bundle records: strict JSON lines, unique
//! ids, existing samples, the vocabularies, four choices and a letter or a well-formed target,
//! media paths inside the bundle, and reference traces well-formed down to every string's `key`.

use super::{Bundle, RawBundle};
use crate::domain::{
    BenchItem, BenchmarkInfo, Category, Cell, Domain, Horizon, Item, Sample, Setting, Split,
};
use crate::json::{JsonError, RECORD, json_lines, parse_json};
use crate::metrics::METRICS_VERSION;
use crate::metrics::text::key;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::str::FromStr;

/// One invalid field: `file:line: field: what is wrong`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldError {
    pub file: String,
    pub line: usize,
    pub field: String,
    pub message: String,
}

impl FieldError {
    pub fn new(
        file: impl Into<String>,
        line: usize,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        FieldError {
            file: file.into(),
            line,
            field: field.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Line 0: a record named by its id rather than a line of a file.
        if self.line == 0 {
            return write!(f, "{}: {}: {}", self.file, self.field, self.message);
        }
        write!(
            f,
            "{}:{}: {}: {}",
            self.file, self.line, self.field, self.message
        )
    }
}

impl JsonError {
    /// The error of a one-line record on line `line` of its file.
    pub fn on_line(&self, file: &str, line: usize) -> FieldError {
        FieldError::new(
            file,
            line + self.line.saturating_sub(1),
            RECORD,
            format!("not valid JSON: {} (column {})", self.message, self.column),
        )
    }
}

/// Collects the errors of one record.
struct Check<'e> {
    file: &'static str,
    line: usize,
    errors: &'e mut Vec<FieldError>,
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_string()
    } else {
        format!("{path}.{name}")
    }
}

impl Check<'_> {
    fn err(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.errors
            .push(FieldError::new(self.file, self.line, field, message));
    }

    fn object<'v>(&mut self, v: &'v Value, field: &str) -> Option<&'v Map<String, Value>> {
        let o = v.as_object();
        if o.is_none() {
            self.err(
                if field.is_empty() { RECORD } else { field },
                "must be a JSON object",
            );
        }
        o
    }

    /// A string field; `required` says whether it may be absent.
    fn string<'v>(
        &mut self,
        obj: &'v Map<String, Value>,
        path: &str,
        name: &str,
        required: bool,
    ) -> Option<&'v str> {
        match obj.get(name) {
            Some(Value::String(s)) => Some(s),
            None if !required => None,
            None => {
                self.err(join(path, name), "is missing");
                None
            }
            Some(_) => {
                self.err(join(path, name), "must be a string");
                None
            }
        }
    }

    fn nonempty(&mut self, obj: &Map<String, Value>, path: &str, name: &str) -> Option<String> {
        let s = self.string(obj, path, name, true)?;
        if s.trim().is_empty() {
            self.err(join(path, name), "must not be empty");
            return None;
        }
        Some(s.to_string())
    }

    /// A string whose `key` (docs/metrics.md § Text comparison) is not empty, so that scoring keeps
    /// it.
    fn keyed(&mut self, obj: &Map<String, Value>, path: &str, name: &str) {
        if let Some(s) = self.string(obj, path, name, true)
            && key(s).is_empty()
        {
            self.err(
                join(path, name),
                format!(
                    "{} has no scoring key (it is empty, punctuation, digits or stop words only)",
                    serde_json::to_string(s).unwrap_or_default()
                ),
            );
        }
    }

    fn vocab<T: FromStr<Err = String>>(
        &mut self,
        obj: &Map<String, Value>,
        path: &str,
        name: &str,
    ) -> Option<T> {
        let s = self.string(obj, path, name, true)?;
        match s.parse() {
            Ok(v) => Some(v),
            Err(e) => {
                self.err(join(path, name), e);
                None
            }
        }
    }

    /// A media path: relative to the bundle root, and never leaving it.
    fn media_path(&mut self, field: &str, v: &Value) {
        let Some(p) = v.as_str() else {
            self.err(field, "must be a string (a path inside the bundle)");
            return;
        };
        if let Err(why) = check_media_path(p) {
            self.err(field, why);
        }
    }

    fn media_paths(&mut self, obj: &Map<String, Value>, path: &str, name: &str) {
        match obj.get(name) {
            None => {}
            Some(Value::Array(items)) => {
                for (i, v) in items.iter().enumerate() {
                    self.media_path(&format!("{}[{i}]", join(path, name)), v);
                }
            }
            Some(_) => self.err(join(path, name), "must be an array of paths"),
        }
    }

    fn array<'v>(
        &mut self,
        obj: &'v Map<String, Value>,
        path: &str,
        name: &str,
        required: bool,
    ) -> &'v [Value] {
        match obj.get(name) {
            Some(Value::Array(a)) => a,
            None if !required => &[],
            None => {
                self.err(join(path, name), "is missing");
                &[]
            }
            Some(_) => {
                self.err(join(path, name), "must be an array");
                &[]
            }
        }
    }

    fn numbers<const N: usize>(&mut self, field: &str, v: &Value) -> Option<[f64; N]> {
        let arr = v.as_array().filter(|a| a.len() == N);
        let nums: Option<Vec<f64>> = arr.and_then(|a| a.iter().map(Value::as_f64).collect());
        match nums {
            Some(n) if n.iter().all(|x| x.is_finite()) => n.try_into().ok(),
            _ => {
                self.err(field, format!("must be an array of {N} numbers"));
                None
            }
        }
    }

    fn index(&mut self, obj: &Map<String, Value>, path: &str, expected: usize) {
        let field = join(path, "index");
        match obj.get("index") {
            Some(Value::Number(n)) if n.as_u64() == Some(expected as u64) => {}
            Some(Value::Number(n)) if n.is_u64() || n.is_i64() => self.err(
                field,
                format!("is {n}, but must equal its position {expected}"),
            ),
            Some(v) => self.err(field, format!("must be the integer {expected}, not {v}")),
            None => self.err(field, "is missing"),
        }
    }

    /// A reference trace (docs/data.md § A benchmark bundle): valid by construction, so scoring
    /// never drops a part.
    fn trace(&mut self, v: &Value, path: &str) {
        let Some(t) = self.object(v, path) else {
            return;
        };
        let states = self.array(t, path, "states", true);
        if t.contains_key("states") && states.is_empty() && t["states"].is_array() {
            self.err(join(path, "states"), "must hold at least one state");
        }
        let actions = self.array(t, path, "actions", false);
        if !states.is_empty() && actions.len() + 1 != states.len() {
            self.err(
                join(path, "actions"),
                format!(
                    "holds {} actions for {} states; a trace has exactly one action fewer than states",
                    actions.len(),
                    states.len()
                ),
            );
        }
        for (k, s) in states.iter().enumerate() {
            let sp = format!("{}[{k}]", join(path, "states"));
            let Some(s) = self.object(s, &sp) else {
                continue;
            };
            self.index(s, &sp, k);
            self.keyed(s, &sp, "description");
            let nodes = self.array(s, &sp, "nodes", true);
            if s.get("nodes").is_some_and(Value::is_array) && nodes.is_empty() {
                self.err(join(&sp, "nodes"), "must hold at least one node");
            }
            for (i, n) in nodes.iter().enumerate() {
                let np = format!("{}[{i}]", join(&sp, "nodes"));
                let Some(n) = self.object(n, &np) else {
                    continue;
                };
                self.keyed(n, &np, "name");
                self.keyed(n, &np, "state");
                if let Some(kind) = n.get("kind")
                    && kind != "object"
                    && kind != "part"
                {
                    self.err(join(&np, "kind"), "must be `object` or `part`");
                }
                if let Some(c) = n.get("center") {
                    self.numbers::<3>(&join(&np, "center"), c);
                }
            }
            for (i, e) in self.array(s, &sp, "edges", false).iter().enumerate() {
                let ep = format!("{}[{i}]", join(&sp, "edges"));
                let Some(e) = self.object(e, &ep) else {
                    continue;
                };
                for name in ["source", "relation", "target"] {
                    self.keyed(e, &ep, name);
                }
            }
        }
        for (k, a) in actions.iter().enumerate() {
            let ap = format!("{}[{k}]", join(path, "actions"));
            let Some(a) = self.object(a, &ap) else {
                continue;
            };
            self.index(a, &ap, k);
            self.keyed(a, &ap, "verb");
            self.keyed(a, &ap, "target");
        }
    }

    fn sample(&mut self, v: &Value) {
        let Some(o) = self.object(v, "") else { return };
        self.nonempty(o, "", "id");
        self.vocab::<Split>(o, "", "split");
        self.vocab::<Domain>(o, "", "domain");
        self.vocab::<Horizon>(o, "", "horizon");
        for name in ["source", "scene", "goal"] {
            self.string(o, "", name, false);
        }
        if let Some(m) = o.get("media")
            && let Some(m) = self.object(m, "media")
        {
            {
                if let Some(video) = m.get("video") {
                    self.media_path("media.video", video);
                }
                if let Some(fps) = m.get("fps")
                    && !fps.as_f64().is_some_and(|f| f > 0.0)
                {
                    self.err("media.fps", "must be a number > 0");
                }
                self.media_paths(m, "media", "frames");
            }
        }
        if let Some(g) = o.get("graph") {
            self.trace(g, "graph");
        }
    }

    /// benchmark.json's fields: ids that are path segments, the metrics version of this build.
    fn benchmark(&mut self, v: &Value) {
        let Some(o) = self.object(v, "") else { return };
        for name in ["id", "name", "version"] {
            self.nonempty(o, "", name);
        }
        // Both name a folder under media.root and are written `id@version` in
        // requests: one safe path segment each.
        for name in ["id", "version"] {
            if let Some(text) = o.get(name).and_then(Value::as_str)
                && !text.is_empty()
                && let Err(m) = check_segment(text)
            {
                self.err(name, m);
            }
        }
        self.string(o, "", "description", false);
        if let Some(m) = self.string(o, "", "metrics", true)
            && m != METRICS_VERSION
        {
            self.err(
                "metrics",
                format!("is `{m}`, but this build scores `{METRICS_VERSION}`"),
            );
        }
    }

    fn item(&mut self, v: &Value) {
        let Some(o) = self.object(v, "") else { return };
        self.nonempty(o, "", "id");
        self.nonempty(o, "", "sample");
        let setting = self.vocab::<Setting>(o, "", "setting");
        let category = self.vocab::<Category>(o, "", "category");
        if let (Some(s), Some(c)) = (setting, category)
            && !Cell::is_valid(s, c)
        {
            self.err(
                "category",
                "`grounding` exists only in the `static` setting",
            );
        }
        self.string(o, "", "template", false);
        self.nonempty(o, "", "question");
        if category == Some(Category::Grounding) {
            self.grounding_answer(o);
        } else if category.is_some() {
            self.choice_answer(o);
        }
        if let Some(i) = o.get("input") {
            self.item_input(i);
        }
        if let Some(r) = o.get("reference") {
            self.item_reference(r);
        }
    }

    /// A grounding item's answer: a `target`, and no choices or letter.
    fn grounding_answer(&mut self, o: &Map<String, Value>) {
        for name in ["choices", "answer"] {
            if o.contains_key(name) {
                self.err(
                    name,
                    "a grounding item has a `target`, not choices and an answer",
                );
            }
        }
        match o.get("target") {
            None => self.err("target", "is missing (a grounding item needs one)"),
            Some(t) => self.target(t),
        }
    }

    /// A multiple-choice item's answer: 4 choices and a letter, and no target.
    fn choice_answer(&mut self, o: &Map<String, Value>) {
        if o.contains_key("target") {
            self.err(
                "target",
                "a multiple-choice item has choices and an answer, not a target",
            );
        }
        match o.get("choices") {
            Some(Value::Array(c)) if c.len() == 4 && c.iter().all(Value::is_string) => {}
            Some(_) => self.err("choices", "must be an array of exactly 4 strings"),
            None => self.err("choices", "is missing (a multiple-choice item needs 4)"),
        }
        match o.get("answer") {
            Some(Value::String(a)) if ["A", "B", "C", "D"].contains(&a.as_str()) => {}
            Some(_) => self.err("answer", "must be one of the letters `A`, `B`, `C`, `D`"),
            None => self.err("answer", "is missing"),
        }
    }

    /// An item's `input`: its media, goal and image size.
    fn item_input(&mut self, i: &Value) {
        let Some(i) = self.object(i, "input") else {
            return;
        };
        // An empty `image` means none (understanding and history items show frames).
        if let Some(img) = i.get("image").filter(|v| v.as_str() != Some("")) {
            self.media_path("input.image", img);
        }
        self.media_paths(i, "input", "frames");
        self.string(i, "input", "goal", false);
        if let Some(size) = i.get("image_size") {
            let ok = size.as_array().is_some_and(|a| {
                a.len() == 2
                    && a.iter().all(|d| {
                        d.as_u64()
                            .is_some_and(|d| d > 0 && d <= u64::from(u32::MAX))
                    })
            });
            if !ok {
                self.err(
                    "input.image_size",
                    "must be [width, height], two positive integers (pixels)",
                );
            }
        }
    }

    /// An item's `reference`: its trace and its evidence.
    fn item_reference(&mut self, r: &Value) {
        let Some(r) = self.object(r, "reference") else {
            return;
        };
        if let Some(t) = r.get("trace") {
            self.trace(t, "reference.trace");
        }
        for (i, e) in self
            .array(r, "reference", "evidence", false)
            .iter()
            .enumerate()
        {
            let ep = format!("reference.evidence[{i}]");
            if let Some(e) = self.object(e, &ep) {
                self.string(e, &ep, "label", true);
                self.string(e, &ep, "content", true);
            }
        }
    }

    fn target(&mut self, t: &Value) {
        let Some(o) = self.object(t, "target") else {
            return;
        };
        let (min, max) = (o.get("min"), o.get("max"));
        match o.get("kind").and_then(Value::as_str) {
            Some("box2d") => self.target_box::<2>(min, max),
            Some("box3d") => self.target_box::<3>(min, max),
            _ => self.err("target.kind", "must be `box2d` or `box3d`"),
        }
    }

    fn target_box<const N: usize>(&mut self, min: Option<&Value>, max: Option<&Value>) {
        let (Some(min), Some(max)) = (min, max) else {
            self.err("target", "needs `min` and `max`");
            return;
        };
        if let (Some(lo), Some(hi)) = (
            self.numbers::<N>("target.min", min),
            self.numbers::<N>("target.max", max),
        ) {
            for axis in 0..N {
                if lo[axis] > hi[axis] {
                    self.err(
                        "target",
                        format!("min {} > max {} on axis {axis}", lo[axis], hi[axis]),
                    );
                }
            }
        }
    }
}

/// The longest benchmark id or version.
pub const MAX_SEGMENT: usize = 64;

/// A benchmark id or version: 1 to 64 of `A-Z a-z 0-9 . _ -`, not `.` or `..`, so that it is
/// one path segment under `media.root`, one URL segment, and never holds the `@` and `/` that
/// `id@version/item` labels are split at.
pub fn check_segment(text: &str) -> Result<(), String> {
    let ok = (1..=MAX_SEGMENT).contains(&text.len())
        && text
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
        && text != "."
        && text != "..";
    if ok {
        Ok(())
    } else {
        Err(format!(
            "must be 1 to {MAX_SEGMENT} of `A-Z a-z 0-9 . _ -`, not `.` or `..` (it names a \
             folder and is part of URLs)"
        ))
    }
}

/// Why a media path is not inside the bundle, if it is not.
pub fn check_media_path(p: &str) -> Result<(), String> {
    if p.is_empty() {
        return Err("must not be empty".into());
    }
    if p.starts_with('/') || p.contains('\\') || p.contains(':') || p.contains('\0') {
        return Err(format!("`{p}` must be a relative path with `/` separators"));
    }
    if p.split('/')
        .any(|part| part.is_empty() || part == "." || part == "..")
    {
        return Err(format!(
            "`{p}` must stay inside the bundle (no empty, `.` or `..` parts)"
        ));
    }
    Ok(())
}

/// Parses and checks every record of one JSON Lines file, then converts the valid ones.
/// Also returns the ids of the records that were refused, so that references to them are not
/// reported a second time.
fn records<T: DeserializeOwned>(
    file: &'static str,
    text: &str,
    errors: &mut Vec<FieldError>,
    check: impl Fn(&mut Check<'_>, &Value),
) -> (Vec<(usize, T)>, HashSet<String>) {
    let mut out = Vec::new();
    let mut refused = HashSet::new();
    for (line, raw) in json_lines(text) {
        let value = match parse_json(raw) {
            Ok(v) => v,
            Err(e) => {
                errors.push(e.on_line(file, line));
                continue;
            }
        };
        let before = errors.len();
        check(
            &mut Check {
                file,
                line,
                errors: &mut *errors,
            },
            &value,
        );
        if errors.len() > before {
            if let Some(id) = value.get("id").and_then(Value::as_str) {
                refused.insert(id.to_string());
            }
            continue;
        }
        match serde_json::from_value::<T>(value) {
            Ok(record) => out.push((line, record)),
            Err(e) => errors.push(FieldError::new(file, line, RECORD, e.to_string())),
        }
    }
    (out, refused)
}

/// Validates a whole bundle: every error of every file, or the typed bundle.
pub fn validate(raw: RawBundle) -> Result<Bundle, Vec<FieldError>> {
    let mut errors = Vec::new();
    let info = benchmark_info(&raw.benchmark, &mut errors);
    let (samples, refused_samples): (Vec<(usize, Sample)>, _) =
        records("samples.jsonl", &raw.samples, &mut errors, |c, v| {
            c.sample(v)
        });
    let sample_lines = sample_lines(&samples, &mut errors);
    let (items, _): (Vec<(usize, Item)>, _) =
        records("items.jsonl", &raw.items, &mut errors, |c, v| c.item(v));
    let bench_items = bench_items(&items, &sample_lines, &refused_samples, &mut errors);
    if items.is_empty() && errors.is_empty() {
        errors.push(FieldError::new(
            "items.jsonl",
            1,
            RECORD,
            "the bundle holds no items",
        ));
    }

    errors.sort_by_key(|e| {
        let order = ["benchmark.json", "samples.jsonl", "items.jsonl"]
            .iter()
            .position(|f| *f == e.file)
            .unwrap_or(3);
        (order, e.line)
    });
    match info {
        Some(info) if errors.is_empty() => Ok(Bundle {
            info,
            samples: samples.into_iter().map(|(_, s)| s).collect(),
            items: bench_items,
            media: raw.media,
            root: raw.root,
        }),
        _ => Err(errors),
    }
}

/// benchmark.json, checked field by field and then typed; `None` when it has errors.
fn benchmark_info(text: &str, errors: &mut Vec<FieldError>) -> Option<BenchmarkInfo> {
    let v = match parse_json(text) {
        Err(e) => {
            errors.push(e.on_line("benchmark.json", 1));
            return None;
        }
        Ok(v) => v,
    };
    let before = errors.len();
    Check {
        file: "benchmark.json",
        line: 1,
        errors: &mut *errors,
    }
    .benchmark(&v);
    if errors.len() != before {
        return None;
    }
    serde_json::from_value::<BenchmarkInfo>(v)
        .map_err(|e| errors.push(FieldError::new("benchmark.json", 1, RECORD, e.to_string())))
        .ok()
}

/// The line of each sample id, with the sample; a repeated id is an error.
fn sample_lines<'s>(
    samples: &'s [(usize, Sample)],
    errors: &mut Vec<FieldError>,
) -> HashMap<&'s str, (usize, &'s Sample)> {
    let mut sample_lines: HashMap<&str, (usize, &Sample)> = HashMap::new();
    for (line, s) in samples {
        if let Some((first, _)) = sample_lines.get(s.id.as_str()) {
            errors.push(FieldError::new(
                "samples.jsonl",
                *line,
                "id",
                format!("`{}` was already used on line {first}", s.id),
            ));
        } else {
            sample_lines.insert(&s.id, (*line, s));
        }
    }
    sample_lines
}

/// The items with their sample's split, domain and horizon; a repeated id or an unknown
/// sample is an error (unless that sample was refused: its own errors are listed).
fn bench_items(
    items: &[(usize, Item)],
    sample_lines: &HashMap<&str, (usize, &Sample)>,
    refused_samples: &HashSet<String>,
    errors: &mut Vec<FieldError>,
) -> Vec<BenchItem> {
    let mut item_lines: HashMap<&str, usize> = HashMap::new();
    let mut bench_items = Vec::with_capacity(items.len());
    for (line, item) in items {
        if let Some(first) = item_lines.get(item.id.as_str()) {
            errors.push(FieldError::new(
                "items.jsonl",
                *line,
                "id",
                format!("`{}` was already used on line {first}", item.id),
            ));
            continue;
        }
        item_lines.insert(&item.id, *line);
        match sample_lines.get(item.sample.as_str()) {
            // The sample's own errors are already listed.
            None if refused_samples.contains(&item.sample) => {}
            None => errors.push(FieldError::new(
                "items.jsonl",
                *line,
                "sample",
                format!("`{}` is not a sample of samples.jsonl", item.sample),
            )),
            Some((_, s)) => bench_items.push(BenchItem {
                item: item.clone(),
                split: s.split,
                domain: s.domain,
                horizon: s.horizon,
            }),
        }
    }
    bench_items
}
