//! Statements with optional filters, built from fixed fragments with each placeholder numbered
//! as its value is bound, so that the numbers and the values cannot drift apart. sqlx's own
//! `QueryBuilder<Any>` writes `?` placeholders, which PostgreSQL refuses; every query of the
//! store is written with `$N`, which both databases accept.

use crate::store::error::{Error, Result};
use sqlx::any::{AnyArguments, AnyRow};
use sqlx::query::QueryAs;
use sqlx::{Any, Arguments, Encode, FromRow, Type};

/// A statement being built: its text and the values bound so far.
pub(super) struct Statement {
    sql: String,
    args: AnyArguments,
}

impl Statement {
    /// A statement that starts with `sql`, a fixed fragment.
    pub(super) fn new(sql: impl Into<String>) -> Statement {
        Statement {
            sql: sql.into(),
            args: AnyArguments::default(),
        }
    }

    /// Appends a fixed fragment (column names, the closed vocabularies): never a value.
    pub(super) fn push(&mut self, fragment: &str) -> &mut Statement {
        self.sql.push_str(fragment);
        self
    }

    /// Binds `value` and appends its placeholder.
    pub(super) fn push_bind<'t, T>(&mut self, value: T) -> Result<&mut Statement>
    where
        T: Encode<'t, Any> + Type<Any>,
    {
        self.args
            .add(value)
            .map_err(|e| Error::internal(format!("cannot bind a value of a statement: {e}")))?;
        self.sql.push_str(&format!("${}", self.args.len()));
        Ok(self)
    }

    /// The statement as a query whose rows are read as `O`.
    pub(super) fn query_as<'q, O>(self) -> QueryAs<'q, Any, O, AnyArguments>
    where
        O: for<'r> FromRow<'r, AnyRow>,
    {
        // Safe: the text is fixed fragments only (`push`); every value is bound.
        sqlx::query_as_with(sqlx::AssertSqlSafe(self.sql), self.args)
    }
}
