//! The evaluation protocol served with every item (docs/protocol.md): the prompt in one of three
//! answer styles — `direct`, `think` and `graph` (Graph-as-Chain-of-Thought) — or `blind` (the
//! direct style with nothing shown), and the ordered media the model is shown (the frames, at
//! their sample's `media.fps` or the protocol's 4 FPS, for understanding and history-conditioned
//! planning, the current image for static-conditioned planning). The templates are the files of
//! `templates/`, versioned together (`VERSION`); this module only fills them in,
//! so HTTP, gRPC and the command line render the same text. Pure: no I/O.

use crate::domain::{CoordMode, Domain, Item, Setting, Target};
use minijinja::value::Serde;
use minijinja::{Environment, Value, context};
use serde::Serialize;
use std::fmt;
use std::str::FromStr;
use std::sync::LazyLock;

pub mod query;

/// The version of the templates, stamped on every rendered prompt.
pub static PROMPTS_VERSION: LazyLock<&'static str> =
    LazyLock::new(|| include_str!("templates/VERSION").trim());

/// The templates, parsed once.
static TEMPLATES: LazyLock<Environment<'static>> = LazyLock::new(|| {
    let mut env = Environment::new();
    // The templates control their white space with `-` markers alone; the newline after a
    // tag is kept, as in plain Jinja.
    let files = [
        ("task.j2", include_str!("templates/task.j2")),
        ("answer.j2", include_str!("templates/answer.j2")),
        ("direct.j2", include_str!("templates/direct.j2")),
        ("think.j2", include_str!("templates/think.j2")),
        ("graph.j2", include_str!("templates/graph.j2")),
        ("blind.j2", include_str!("templates/blind.j2")),
    ];
    for (name, source) in files {
        env.add_template(name, source)
            .unwrap_or_else(|e| panic!("template {name}: {e}"));
    }
    env
});

/// How the model is asked to answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Style {
    /// The answer only.
    Direct,
    /// Free-form thinking in `<think>`, then the answer.
    Think,
    /// Graph-as-Chain-of-Thought: `<graph>`, `<evidence>`, then `<answer>`.
    Graph,
    /// `direct` with no media: the text says what would be shown and that it is not. A blind
    /// run finds the questions answerable without the frames.
    Blind,
}

impl Style {
    pub const ALL: [Style; 4] = [Style::Direct, Style::Think, Style::Graph, Style::Blind];

    pub fn as_str(self) -> &'static str {
        match self {
            Style::Direct => "direct",
            Style::Think => "think",
            Style::Graph => "graph",
            Style::Blind => "blind",
        }
    }

    fn template(self) -> &'static str {
        match self {
            Style::Direct => "direct.j2",
            Style::Think => "think.j2",
            Style::Graph => "graph.j2",
            Style::Blind => "blind.j2",
        }
    }
}

impl fmt::Display for Style {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Style {
    type Err = String;
    fn from_str(s: &str) -> Result<Style, String> {
        Style::ALL
            .into_iter()
            .find(|style| style.as_str() == s)
            .ok_or_else(|| {
                format!("unknown prompt style `{s}`; expected direct, think, graph or blind")
            })
    }
}

/// Whether a grounding item asks for a 2D point or a 3D one (from its target's kind, which
/// the server knows for every split).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dims {
    Two,
    Three,
}

impl Dims {
    pub fn of(target: &Target) -> Dims {
        match target {
            Target::Box2d { .. } => Dims::Two,
            Target::Box3d { .. } => Dims::Three,
        }
    }
}

/// One input the model is shown, in order.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct MediaInput {
    /// `frame` (a video frame, 4 FPS) or `image` (the current image).
    pub kind: &'static str,
    /// The path the item gives: inside the bundle for an open split, the served name for an
    /// evaluation item (whose paths are never shown).
    pub path: String,
    /// Where the server serves it (`/api/v1/media/{benchmark}/{name}`), relative to the
    /// server's root; empty when the file is not held.
    pub url: String,
}

/// A rendered prompt: the text to send, the media to send with it, in order.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Prompt {
    pub item: String,
    pub style: Style,
    /// The templates' version (`chronograph-prompts-v2`).
    pub version: &'static str,
    /// The coordinate convention the text asks for, which the submission must then name.
    pub coord_mode: CoordMode,
    pub text: String,
    pub media: Vec<MediaInput>,
}

/// What an item needs to be rendered, besides its public fields.
#[derive(Clone, Copy)]
pub struct Context<'a> {
    /// Inherited from the item's sample.
    pub domain: Domain,
    /// For a grounding item: 2D or 3D (`None` for multiple choice).
    pub dims: Option<Dims>,
    /// The frame rate of the sample's frames (`media.fps`); the protocol's 4 when it gives none.
    pub fps: Option<f64>,
    /// Maps a media path to its URL (`""` for a file that is not held).
    pub media_url: &'a dyn Fn(&str) -> String,
}

#[derive(Clone, Debug, Serialize)]
struct ChoiceView<'a> {
    letter: char,
    text: &'a str,
}

#[derive(Clone, Debug, Serialize)]
struct GroundingView {
    dims: u8,
    coord_mode: &'static str,
    width: Option<u32>,
    height: Option<u32>,
}

/// The slot of the reply skeleton inside `<answer>`: `X` for a letter, `[u, v]`, `[x, y]` or
/// `[x, y, z]` for a point.
pub fn answer_slot(dims: Option<Dims>, coord_mode: CoordMode) -> &'static str {
    match (dims, coord_mode) {
        (None, _) => "X",
        (Some(Dims::Three), _) => "[x, y, z]",
        (Some(Dims::Two), CoordMode::Norm01) => "[u, v]",
        (Some(Dims::Two), CoordMode::Rel1000 | CoordMode::Pixels) => "[x, y]",
    }
}

/// The ordered media of an item under the protocol: its frames for understanding and
/// history-conditioned planning, its current image for static-conditioned planning.
pub fn media(item: &Item, media_url: &dyn Fn(&str) -> String) -> Vec<MediaInput> {
    let (kind, paths): (&'static str, Vec<&String>) = match item.setting {
        Setting::Understanding | Setting::History => ("frame", item.input.frames.iter().collect()),
        Setting::Static => ("image", item.input.image.iter().collect()),
    };
    paths
        .into_iter()
        .filter(|p| !p.is_empty())
        .map(|p| MediaInput {
            kind,
            path: p.clone(),
            url: media_url(p),
        })
        .collect()
}

/// The name the server serves a media file under: the first 32 hex digits (128 bits) of the
/// SHA-256 of its content, and its path's extension in lower case (`bin` when it has none of
/// at most 8 letters and digits). It says nothing of the sample, the frame's order or its time,
/// which the bundle's path (`media/s0001/000013.png`) tells: with such names, the frame after a
/// planning item's last one is not one guessed URL away.
pub fn media_name(digest: &str, path: &str) -> String {
    let ext = path
        .rsplit_once('.')
        .map(|(stem, ext)| (stem, ext.to_ascii_lowercase()))
        .filter(|(stem, ext)| {
            !stem.ends_with('/')
                && (1..=8).contains(&ext.len())
                && ext.bytes().all(|b| b.is_ascii_alphanumeric())
        })
        .map_or_else(|| "bin".to_string(), |(_, ext)| ext);
    let hash: String = digest.chars().take(32).collect();
    format!("{hash}.{ext}")
}

/// An evaluation item's public JSON with its media paths (`input.frames`, `input.image`)
/// replaced by the names they are served under, `""` for a file that is not held: what the API
/// and an offline prompt show of it, so that no path tells the sample, order or time of a frame.
pub fn hide_media_paths(item: &mut serde_json::Value, name_of: &dyn Fn(&str) -> Option<String>) {
    let Some(input) = item
        .get_mut("input")
        .and_then(serde_json::Value::as_object_mut)
    else {
        return;
    };
    let hide = |v: &mut serde_json::Value| {
        if let Some(path) = v.as_str().filter(|p| !p.is_empty()) {
            *v = serde_json::Value::String(name_of(path).unwrap_or_default());
        }
    };
    if let Some(frames) = input
        .get_mut("frames")
        .and_then(serde_json::Value::as_array_mut)
    {
        frames.iter_mut().for_each(hide);
    }
    if let Some(image) = input.get_mut("image") {
        hide(image);
    }
}

/// The protocol's frame rate when a sample gives none (data.md: the video prefix at 4 FPS).
pub const PROTOCOL_FPS: f64 = 4.0;

/// A frame rate as the prompt writes it: `4`, `2.5`, `29.97` (three significant digits past
/// the point at most, no trailing zeros; `0.0004`, `1e300` as Rust's shortest forms in
/// exponent notation); the protocol's 4 for none, or for one that is not a positive number.
pub fn fps_text(fps: Option<f64>) -> String {
    let fps = fps
        .filter(|f| f.is_finite() && *f > 0.0)
        .unwrap_or(PROTOCOL_FPS);
    if !(0.001..1e6).contains(&fps) {
        return format!("{fps:e}");
    }
    let text = format!("{fps:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// Renders an item's prompt in `style`, asking for points in `coord_mode`.
pub fn render(item: &Item, style: Style, coord_mode: CoordMode, cx: Context<'_>) -> Prompt {
    let shown = media(item, cx.media_url);
    let n_frames = shown.len();
    let media = if style == Style::Blind {
        Vec::new()
    } else {
        shown
    };
    let choices: Option<Vec<ChoiceView<'_>>> = item.choices.as_ref().map(|c| {
        c.iter()
            .zip(['A', 'B', 'C', 'D'])
            .map(|(text, letter)| ChoiceView { letter, text })
            .collect()
    });
    let dims = if item.is_grounding() {
        Some(cx.dims.unwrap_or(Dims::Two))
    } else {
        None
    };
    let grounding = dims.map(|d| GroundingView {
        dims: match d {
            Dims::Two => 2,
            Dims::Three => 3,
        },
        coord_mode: coord_mode.as_str(),
        width: item.input.image_size.map(|s| s[0]),
        height: item.input.image_size.map(|s| s[1]),
    });
    let goal = item.input.goal.as_deref().filter(|g| !g.trim().is_empty());
    let template = TEMPLATES
        .get_template(style.template())
        .expect("every style has its template");
    let text = template
        .render(context! {
            setting => item.setting.as_str(),
            domain => cx.domain.as_str(),
            n_frames => n_frames,
            fps => fps_text(cx.fps),
            blind => style == Style::Blind,
            goal => goal,
            question => item.question.trim(),
            choices => Value::from(Serde(&choices)),
            grounding => Value::from(Serde(&grounding)),
            answer_slot => answer_slot(dims, coord_mode),
        })
        .expect("the templates render every item");
    Prompt {
        item: item.id.clone(),
        style,
        version: *PROMPTS_VERSION,
        coord_mode,
        text: text.trim().to_owned(),
        media,
    }
}

#[cfg(test)]
mod tests;
