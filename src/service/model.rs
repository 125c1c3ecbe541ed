//! Checking the model a submission is for (the type is the domain's `ModelInfo`), with each
//! problem named as a field of the request.

use crate::domain::ModelInfo;
use crate::error::{Detail, Error, Result};

/// Refuses an empty name and any field over its limit, naming each (with the limit) as a field
/// of `record`.
pub fn check_model(model: &ModelInfo, record: &str) -> Result<()> {
    let details: Vec<Detail> = model
        .problems()
        .into_iter()
        .map(|(field, message)| Detail {
            record: record.into(),
            field: format!("model.{field}"),
            message,
        })
        .collect();
    if details.is_empty() {
        Ok(())
    } else {
        Err(Error::invalid("invalid model", details))
    }
}
