//! The requests of the read use cases, as types: a page of items, an item's prompt, a
//! leaderboard and a breakdown. Each transport builds one (HTTP from its query string, gRPC
//! from its message) and hands it to the service, so that a default (the eval split, `norm01`,
//! the page size) is written here once and not in each transport. The fields are the HTTP
//! query's names, in the order a route lists them in its errors; `serde` and `utoipa` read them
//! from here, so the query string and the OpenAPI document cannot drift apart.

use super::{BenchmarkRef, BoardFilter, DEFAULT_PAGE, RunFilter};
use crate::domain::{Category, CoordMode, Domain, Horizon, ItemFilter, Setting, Split};
use crate::error::{Error, Result};
use crate::metrics::breakdown::Facet;
use crate::protocol::Style;
use serde::Deserialize;

/// The coordinate convention of a request that names none: of a prompt, a submission, a
/// batch of rewards.
pub const DEFAULT_COORD_MODE: CoordMode = CoordMode::Norm01;

/// The split a leaderboard or a breakdown is of when a request names none: the one the
/// benchmark ranks by.
const DEFAULT_BOARD_SPLIT: Split = Split::Eval;

/// A value read with its type's `FromStr`, so that a bad one is refused in that type's words
/// (a vocabulary's "one of …", the standard library's for a number) and the transport can
/// name the parameter it came in.
pub fn from_text<'de, D, T>(d: D) -> std::result::Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: std::str::FromStr,
    T::Err: std::fmt::Display,
{
    Option::<String>::deserialize(d)?
        .map(|text| text.parse().map_err(serde::de::Error::custom))
        .transpose()
}

/// The benchmark a request names: `id` (or `id@version`) and the request's `version`.
fn benchmark_of(id: &str, version: Option<&str>) -> Result<BenchmarkRef> {
    BenchmarkRef::parse(id, version)
}

/// A page of a version's items: which items, where the page starts and how long it is.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ItemQuery {
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Split>)]
    pub split: Option<Split>,
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Setting>)]
    pub setting: Option<Setting>,
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Category>)]
    pub category: Option<Category>,
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Domain>)]
    pub domain: Option<Domain>,
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Horizon>)]
    pub horizon: Option<Horizon>,
    /// `next_cursor` of the previous page
    #[serde(default)]
    pub cursor: Option<String>,
    /// 1 to 500, default 50
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<u32>)]
    pub limit: Option<u32>,
    /// The benchmark version; default the current one
    #[serde(default)]
    pub version: Option<String>,
}

impl ItemQuery {
    /// The items asked for.
    pub fn filter(&self) -> ItemFilter {
        ItemFilter {
            split: self.split,
            setting: self.setting,
            category: self.category,
            domain: self.domain,
            horizon: self.horizon,
        }
    }

    /// The page size asked for, [`DEFAULT_PAGE`] when none is.
    pub fn limit(&self) -> u32 {
        self.limit.unwrap_or(DEFAULT_PAGE)
    }

    /// The benchmark `id` of the version asked for.
    pub fn benchmark(&self, id: &str) -> Result<BenchmarkRef> {
        benchmark_of(id, self.version.as_deref())
    }
}

/// An item's prompt: its style and the coordinate convention a grounding prompt asks for.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct PromptQuery {
    /// direct (default), think, graph or blind (no media)
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Style>)]
    pub style: Option<Style>,
    /// norm01 (default), rel1000 or pixels: the convention a grounding prompt asks for
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<CoordMode>)]
    pub coord_mode: Option<CoordMode>,
    /// The benchmark version; default the current one
    #[serde(default)]
    pub version: Option<String>,
}

impl PromptQuery {
    /// The style asked for, `direct` when none is.
    pub fn style(&self) -> Style {
        self.style.unwrap_or(Style::Direct)
    }

    /// The coordinate convention asked for, `norm01` when none is.
    pub fn coord_mode(&self) -> CoordMode {
        self.coord_mode.unwrap_or(DEFAULT_COORD_MODE)
    }

    /// The benchmark `id` of the version asked for.
    pub fn benchmark(&self, id: &str) -> Result<BenchmarkRef> {
        benchmark_of(id, self.version.as_deref())
    }
}

/// A leaderboard: its split, the part of it ranked, the run conditions it is narrowed to and
/// the version.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct BoardQuery {
    /// default eval
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Split>)]
    pub split: Option<Split>,
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Domain>)]
    pub domain: Option<Domain>,
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Horizon>)]
    pub horizon: Option<Horizon>,
    /// The benchmark version; default the current one
    #[serde(default)]
    pub version: Option<String>,
    /// Only submissions whose model info has this prompt_style (baselines stay)
    #[serde(default)]
    pub prompt_style: Option<String>,
    /// Only this frames_protocol (baselines stay)
    #[serde(default)]
    pub frames_protocol: Option<String>,
    /// Only this reasoning_effort (baselines stay)
    #[serde(default)]
    pub reasoning_effort: Option<String>,
    /// Only this base_model (baselines stay)
    #[serde(default)]
    pub base_model: Option<String>,
}

impl BoardQuery {
    /// The split asked for, eval when none is.
    pub fn split(&self) -> Split {
        self.split.unwrap_or(DEFAULT_BOARD_SPLIT)
    }

    /// The part of the split ranked.
    pub fn filter(&self) -> BoardFilter {
        BoardFilter {
            domain: self.domain,
            horizon: self.horizon,
        }
    }

    /// The run conditions the board is narrowed to (none: every row). A condition longer than
    /// a submission's model information may hold matches no row, and is refused: boards are
    /// kept per condition, so its length bounds what an anonymous caller can make the server
    /// hold.
    pub fn runs(&self) -> Result<RunFilter> {
        for (name, value) in [
            ("prompt_style", &self.prompt_style),
            ("frames_protocol", &self.frames_protocol),
            ("reasoning_effort", &self.reasoning_effort),
            ("base_model", &self.base_model),
        ] {
            let limit = crate::domain::ModelInfo::LIMITS
                .iter()
                .find(|(field, _)| *field == name)
                .map_or(crate::domain::ModelInfo::NAME_LIMIT, |(_, limit)| *limit);
            if let Some(text) = value
                && text.chars().count() > limit
            {
                return Err(Error::BadRequest(format!(
                    "`{name}` is longer than {limit} characters, which no submission's \
                     model information may be"
                )));
            }
        }
        Ok(RunFilter {
            prompt_style: self.prompt_style.clone(),
            frames_protocol: self.frames_protocol.clone(),
            reasoning_effort: self.reasoning_effort.clone(),
            base_model: self.base_model.clone(),
        })
    }

    /// The benchmark `id` of the version asked for.
    pub fn benchmark(&self, id: &str) -> Result<BenchmarkRef> {
        benchmark_of(id, self.version.as_deref())
    }
}

/// A breakdown of a split's board: the facet its items are grouped by, the split and the
/// version.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct BreakdownQuery {
    /// source, template, domain, horizon or grounding (2D and 3D targets apart)
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Facet, required = true)]
    pub by: Option<Facet>,
    /// default eval
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<Split>)]
    pub split: Option<Split>,
    /// The benchmark version; default the current one
    #[serde(default)]
    pub version: Option<String>,
}

impl BreakdownQuery {
    /// The facet asked for; it has no default.
    pub fn by(&self) -> Result<Facet> {
        self.by.ok_or_else(|| {
            Error::BadRequest(
                "query parameter `by` is required: source, template, domain, horizon or grounding"
                    .into(),
            )
        })
    }

    /// The split asked for, eval when none is.
    pub fn split(&self) -> Split {
        self.split.unwrap_or(DEFAULT_BOARD_SPLIT)
    }

    /// The benchmark `id` of the version asked for.
    pub fn benchmark(&self, id: &str) -> Result<BenchmarkRef> {
        benchmark_of(id, self.version.as_deref())
    }
}
