//! The protocol use case (docs/protocol.md): an item's prompt in a style and its media, rendered
//! from the public item. A grounding item's 2D or 3D comes from the scoring set, which knows the
//! target of every split; nothing else of the truth reaches the text. A prompt is also served
//! as its encoded JSON, kept per version, benchmark pin, item, style and coordinate mode
//! (`Catalog::body`): the same bytes for every caller.

use super::{BenchmarkRef, MediaNames, PromptQuery, Service};
use crate::domain::CoordMode;
use crate::error::{Error, Result};
use crate::metrics::{AnswerKey, ScoringSet};
use crate::protocol::{self, Dims, Prompt, Style};
use crate::service::items::{BodyKey, encoded};
use crate::store::BenchmarkVersion;
use bytes::Bytes;

impl Service {
    /// One item's prompt.
    pub async fn prompt(
        &self,
        benchmark: &BenchmarkRef,
        id: &str,
        query: &PromptQuery,
    ) -> Result<Prompt> {
        let version = self.resolve(benchmark).await?;
        self.prompt_of(benchmark, &version, id, query).await
    }

    /// `prompt`, as the JSON the HTTP API serves, encoded once per what determines it.
    pub async fn prompt_json(
        &self,
        benchmark: &BenchmarkRef,
        id: &str,
        query: &PromptQuery,
    ) -> Result<Bytes> {
        let version = self.resolve(benchmark).await?;
        let key = BodyKey::Prompt {
            version_pk: version.pk,
            benchmark: (benchmark.id.clone(), benchmark.version.clone()),
            id: id.to_owned(),
            style: query.style(),
            coord_mode: query.coord_mode(),
        };
        let encode = async { encoded(&self.prompt_of(benchmark, &version, id, query).await?) };
        self.inner.catalog.body(key, encode).await
    }

    /// One item's prompt, of a resolved version.
    async fn prompt_of(
        &self,
        benchmark: &BenchmarkRef,
        version: &BenchmarkVersion,
        id: &str,
        query: &PromptQuery,
    ) -> Result<Prompt> {
        let item = self.item_of(version, id).await?;
        let mut prompts = self
            .prompts(benchmark, version, std::slice::from_ref(&item), query)
            .await?;
        prompts
            .pop()
            .ok_or_else(|| Error::internal("no prompt rendered"))
    }

    /// The prompts of items as the API gives them, read from `version` (resolved once from
    /// `benchmark`, whose pin, if any, the media URLs carry).
    pub async fn prompts(
        &self,
        benchmark: &BenchmarkRef,
        version: &BenchmarkVersion,
        items: &[super::ItemView],
        query: &PromptQuery,
    ) -> Result<Vec<Prompt>> {
        let set = self.scoring_set(version).await?;
        let names = self.media_names(version).await?;
        let (style, coord_mode) = (query.style(), query.coord_mode());
        items
            .iter()
            .map(|v| render_public(v, &set, &names, benchmark, style, coord_mode))
            .collect()
    }
}

/// Where the server serves the media file of `benchmark` that is served as `name`
/// (`protocol::media_name`), relative to its root: of the version a request pinned, or (with
/// none) of the current one, so that an unpinned prompt is the same text online and offline.
pub fn media_url(benchmark: &str, version: Option<&str>, name: &str) -> String {
    let url = format!(
        "/api/v1/media/{}/{}",
        encode(benchmark, false),
        encode(name, false)
    );
    match version {
        Some(v) => format!("{url}?version={}", encode(v, false)),
        None => url,
    }
}

/// Percent-encodes all but the unreserved characters (and `/` between path segments).
fn encode(s: &str, keep_slash: bool) -> String {
    let mut out = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) || (keep_slash && b == b'/') {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

fn render_public(
    v: &super::ItemView,
    set: &ScoringSet,
    names: &MediaNames,
    benchmark: &BenchmarkRef,
    style: Style,
    coord_mode: CoordMode,
) -> Result<Prompt> {
    let item = v.item()?;
    let dims = set
        .position(&item.id)
        .and_then(|pos| match &set.items[pos].key {
            AnswerKey::Grounding { target, .. } => Some(Dims::of(target)),
            AnswerKey::Choice { .. } => None,
        });
    Ok(render_item(
        &item,
        v.domain()?,
        dims,
        names,
        benchmark,
        (style, coord_mode),
    ))
}

/// An item's prompt as the server serves it: the public `item`, its grounding target's `dims`,
/// its media by their served `names` and URLs. The one rendering of a served prompt, which
/// `prompt --bundle` calls too.
pub fn render_item(
    item: &crate::domain::Item,
    domain: crate::domain::Domain,
    dims: Option<Dims>,
    names: &MediaNames,
    benchmark: &BenchmarkRef,
    (style, coord_mode): (Style, CoordMode),
) -> Prompt {
    let url = |p: &str| {
        names.served(p).map_or_else(String::new, |name| {
            media_url(&benchmark.id, benchmark.version.as_deref(), name)
        })
    };
    protocol::render(
        item,
        style,
        coord_mode,
        protocol::Context {
            domain,
            dims,
            fps: names.frame_rate(&item.sample),
            media_url: &url,
        },
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn media_urls_are_encoded() {
        assert_eq!(
            super::media_url("a b", None, "0f.png"),
            "/api/v1/media/a%20b/0f.png"
        );
        assert_eq!(
            super::media_url("demo", Some("v 2"), "0f.png"),
            "/api/v1/media/demo/0f.png?version=v%202"
        );
    }
}
