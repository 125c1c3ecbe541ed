//! The benchmark's own types, pure data with the serde shapes of data.md: the vocabularies, the
//! ChronoGraph trace, bundle records, predictions and scores. Nothing here does I/O.

pub mod model;
pub mod prediction;
pub mod record;
pub mod score;
pub mod trace;
pub mod vocab;

pub use model::ModelInfo;
pub use prediction::{Prediction, PredictionBody};
pub use record::{
    BenchItem, BenchmarkInfo, Item, ItemInput, Letter, Reference, Sample, SampleMedia, Target,
};
pub use score::{
    COMPONENT_NAMES, CellCounts, Components, Figure, GraphMeans, ItemRecord, ItemScore, Row,
};
pub use trace::{Action, Edge, Evidence, Node, NodeKind, State, Trace};
pub use vocab::{Category, Cell, CoordMode, Domain, Horizon, ItemFilter, Setting, Split};
