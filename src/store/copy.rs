//! Moving a deployment between stores (`chronograph migrate-store`): every table's rows copied
//! from one store into a new, empty one, keys kept, in one transaction on the target and from
//! one snapshot of the source, so that the copy is whole or absent and serves the same bytes
//! (tests/postgres.rs). Media files stay where `media.root` keeps them.

use super::{Dialect, Store};
use crate::store::error::{Error, Result};
use sqlx::Row;
use tokio_stream::StreamExt;

/// How a column is read and bound.
#[derive(Clone, Copy)]
enum Kind {
    Int,
    OptInt,
    Real,
    OptReal,
    Text,
    OptText,
    Blob,
    OptBlob,
}

use Kind::{Blob, Int, OptBlob, OptInt, OptReal, OptText, Real, Text};

/// A table to copy: its name, its columns, and the order rows are read in.
struct Table {
    name: &'static str,
    columns: &'static [(&'static str, Kind)],
    order: &'static str,
    /// Whether `pk` is a generated key whose sequence must pass the copied ones (PostgreSQL).
    identity: bool,
}

/// The tables, parents before children. SQLite's pre-0008 tables (`item_scores`,
/// `submission_predictions`) are empty once a store is opened, and are not copied.
const TABLES: &[Table] = &[
    Table {
        name: "benchmark_versions",
        columns: &[
            ("pk", Int),
            ("benchmark", Text),
            ("version", Text),
            ("name", Text),
            ("description", Text),
            ("metrics", Text),
            ("imported_at", Text),
        ],
        order: "pk",
        identity: true,
    },
    Table {
        name: "samples",
        columns: &[
            ("version_pk", Int),
            ("id", Text),
            ("split", Text),
            ("domain", Text),
            ("horizon", Text),
            ("public", Text),
            ("truth", Text),
        ],
        order: "version_pk, id",
        identity: false,
    },
    Table {
        name: "items",
        columns: &[
            ("version_pk", Int),
            ("pos", Int),
            ("id", Text),
            ("sample", Text),
            ("split", Text),
            ("setting", Text),
            ("category", Text),
            ("domain", Text),
            ("horizon", Text),
            ("public", Text),
            ("truth", Text),
        ],
        order: "version_pk, pos",
        identity: false,
    },
    Table {
        name: "media",
        columns: &[
            ("version_pk", Int),
            ("path", Text),
            ("stored_as", Text),
            ("bytes", Int),
            ("digest", OptText),
        ],
        order: "version_pk, path",
        identity: false,
    },
    Table {
        name: "current_versions",
        columns: &[("benchmark", Text), ("version_pk", Int), ("since", Text)],
        order: "benchmark",
        identity: false,
    },
    Table {
        name: "deployment_secrets",
        columns: &[("name", Text), ("value", Text)],
        order: "name",
        identity: false,
    },
    Table {
        name: "teams",
        columns: &[
            ("pk", Int),
            ("name", Text),
            ("token_hash", Blob),
            ("created_at", Text),
        ],
        order: "pk",
        identity: true,
    },
    Table {
        name: "team_tokens",
        columns: &[
            ("pk", Int),
            ("team_pk", Int),
            ("scope", Text),
            ("token_hash", Blob),
            ("created_at", Text),
        ],
        order: "pk",
        identity: true,
    },
    Table {
        name: "phases",
        columns: &[
            ("pk", Int),
            ("version_pk", Int),
            ("name", Text),
            ("opens_at", Text),
            ("closes_at", OptText),
            ("part", Text),
            ("private_fraction", Real),
            ("board_shown", Int),
            ("eval_per_day", OptInt),
            ("eval_total", OptInt),
            ("ladder_step", OptReal),
            ("finals", Int),
        ],
        order: "pk",
        identity: true,
    },
    Table {
        name: "submissions",
        columns: &[
            ("pk", Int),
            ("id", Text),
            ("version_pk", Int),
            ("team_pk", Int),
            ("split", Text),
            ("model", Text),
            ("coord_mode", Text),
            ("public", Int),
            ("baseline", Int),
            ("hidden", Int),
            ("created_at", Text),
            ("metrics", Text),
            ("fingerprint", Text),
            ("row", Text),
            ("idempotency_key", OptText),
            ("request_hash", OptText),
            ("entry", Int),
            ("answer_digests", OptBlob),
            ("phase_pk", OptInt),
            ("final", Int),
            ("entry_key", OptText),
        ],
        order: "pk",
        identity: true,
    },
    Table {
        name: "submission_data",
        columns: &[
            ("submission_pk", Int),
            ("predictions", Blob),
            ("scores", Blob),
        ],
        order: "submission_pk",
        identity: false,
    },
];

/// The tables a store must have no rows in to be a copy's target.
/// (A store that has made its own deployment secret would keep eval resamples of its own.)
const MUST_BE_EMPTY: &[&str] = &[
    "benchmark_versions",
    "teams",
    "submissions",
    "deployment_secrets",
    "phases",
];

/// Refuses a target that holds rows already (`MUST_BE_EMPTY`).
async fn check_empty(target: &Store) -> Result<()> {
    for table in MUST_BE_EMPTY {
        let sql = format!("SELECT COUNT(*) FROM {table}");
        let (n,): (i64,) = sqlx::query_as(sqlx::AssertSqlSafe(sql))
            .fetch_one(&target.pool)
            .await?;
        if n > 0 {
            return Err(Error::Conflict(format!(
                "the target store already holds {n} rows of `{table}`: migrate-store fills \
                 a new, empty database"
            )));
        }
    }
    Ok(())
}

/// Binds column `i` of a source row to `q`, read as its kind says.
fn bind_column<'q>(
    q: sqlx::query::Query<'q, sqlx::Any, sqlx::any::AnyArguments>,
    row: &sqlx::any::AnyRow,
    i: usize,
    kind: Kind,
) -> std::result::Result<sqlx::query::Query<'q, sqlx::Any, sqlx::any::AnyArguments>, sqlx::Error> {
    Ok(match kind {
        Int => q.bind(row.try_get::<i64, _>(i)?),
        OptInt => q.bind(row.try_get::<Option<i64>, _>(i)?),
        Real => q.bind(row.try_get::<f64, _>(i)?),
        OptReal => q.bind(row.try_get::<Option<f64>, _>(i)?),
        Text => q.bind(row.try_get::<String, _>(i)?),
        OptText => q.bind(row.try_get::<Option<String>, _>(i)?),
        Blob => q.bind(row.try_get::<Vec<u8>, _>(i)?),
        OptBlob => q.bind(row.try_get::<Option<Vec<u8>>, _>(i)?),
    })
}

/// Copies one table's rows from the source's snapshot into the target's transaction; returns
/// how many. On PostgreSQL, a generated key's sequence is moved past the copied keys.
async fn copy_table(
    source: &mut sqlx::AnyConnection,
    tx: &mut sqlx::AnyConnection,
    target: Dialect,
    table: &Table,
    progress: &mut impl FnMut(&str, u64),
) -> Result<u64> {
    let names: Vec<&str> = table.columns.iter().map(|(c, _)| *c).collect();
    let select = format!(
        "SELECT {} FROM {} ORDER BY {}",
        names.join(", "),
        table.name,
        table.order
    );
    let placeholders: Vec<String> = (1..=names.len()).map(|i| format!("${i}")).collect();
    let insert = format!(
        "INSERT INTO {} ({}) VALUES ({})",
        table.name,
        names.join(", "),
        placeholders.join(", ")
    );
    let mut n = 0u64;
    {
        // Safe: table and column names are the constants above.
        let mut rows = sqlx::query(sqlx::AssertSqlSafe(select)).fetch(&mut *source);
        while let Some(row) = rows.next().await {
            let row = row?;
            let mut q = sqlx::query(sqlx::AssertSqlSafe(insert.clone()));
            for (i, (column, kind)) in table.columns.iter().enumerate() {
                q = bind_column(q, &row, i, *kind).map_err(|e| {
                    Error::internal(format!("copying {}.{column}: {e}", table.name))
                })?;
            }
            q.execute(&mut *tx).await?;
            n += 1;
            if n.is_multiple_of(1_000) {
                progress(table.name, n);
            }
        }
    }
    progress(table.name, n);
    if table.identity && target == Dialect::Postgres {
        let sql = format!(
            "SELECT setval(pg_get_serial_sequence('{0}', 'pk'), \
             (SELECT COALESCE(MAX(pk), 0) + 1 FROM {0}), false)",
            table.name
        );
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .execute(&mut *tx)
            .await?;
    }
    Ok(n)
}

/// Copies the board generations: at least the source's, so that no cache keyed by one is
/// mistaken for current (the target's triggers counted the copied submissions). Returns how
/// many.
async fn copy_generations(
    source: &mut sqlx::AnyConnection,
    tx: &mut sqlx::AnyConnection,
) -> Result<u64> {
    let generations: Vec<(i64, String, i64)> =
        sqlx::query_as("SELECT version_pk, split, value FROM board_generations")
            .fetch_all(&mut *source)
            .await?;
    for (version_pk, split, value) in &generations {
        sqlx::query(
            "INSERT INTO board_generations (version_pk, split, value) VALUES ($1, $2, $3)
             ON CONFLICT (version_pk, split) DO UPDATE SET value = CASE
                 WHEN excluded.value > board_generations.value THEN excluded.value
                 ELSE board_generations.value END",
        )
        .bind(version_pk)
        .bind(split)
        .bind(value)
        .execute(&mut *tx)
        .await?;
    }
    Ok(generations.len() as u64)
}

impl Store {
    /// Copies every row of this store into `target`, which must hold nothing yet; returns the
    /// rows copied per table. Writes to this store after the copy's snapshot are not copied:
    /// stop the servers first.
    pub async fn copy_into(
        &self,
        target: &Store,
        mut progress: impl FnMut(&str, u64),
    ) -> Result<Vec<(&'static str, u64)>> {
        check_empty(target).await?;
        // One snapshot of the source: every table as of one moment.
        let mut source = match self.dialect {
            Dialect::Sqlite => self.pool.begin().await?,
            Dialect::Postgres => {
                self.pool
                    .begin_with("BEGIN ISOLATION LEVEL REPEATABLE READ READ ONLY")
                    .await?
            }
        };
        let mut tx = target.begin_immediate().await?;
        let mut copied = Vec::new();
        for table in TABLES {
            let n = copy_table(&mut source, &mut tx, target.dialect, table, &mut progress).await?;
            copied.push((table.name, n));
        }
        copied.push((
            "board_generations",
            copy_generations(&mut source, &mut tx).await?,
        ));
        tx.commit().await?;
        source.rollback().await?;
        Ok(copied)
    }
}
