//! The rules per record: a reference trace, a sample, the benchmark info, an item with its
//! input, answer, reference and grounding target.

use super::{Check, check_segment, join};
use crate::domain::{Category, Cell, Domain, Horizon, Setting, Split};
use crate::metrics::METRICS_VERSION;
use serde_json::{Map, Value};

impl Check<'_> {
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

    pub(super) fn sample(&mut self, v: &Value) {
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
    pub(super) fn benchmark(&mut self, v: &Value) {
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

    pub(super) fn item(&mut self, v: &Value) {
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
