//! Flat tables in parquet: columns of strings, integers, floats and lists of strings or
//! integers, each nullable or not, written with the parquet crate's column writer (no Arrow)
//! and read back row by row as JSON values. This is all the `hf` form needs, and the files are
//! what pyarrow and Hugging Face `datasets` read: UTF-8 strings, INT64, DOUBLE and three-level
//! LIST groups, zstd-compressed, in row groups of `ROW_GROUP` rows.

use parquet::basic::{Compression, ZstdLevel};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::record::Field;
use parquet::schema::parser::parse_message_type;
use serde_json::{Map, Value};
use std::path::Path;
use std::sync::Arc;

/// Rows per row group: small enough that a reader streams, large enough to compress well.
const ROW_GROUP: usize = 1024;

/// What a column holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Str,
    Int,
    Float,
    StrList,
    IntList,
}

/// A column: its name, what it holds, and whether it may be null.
#[derive(Clone, Copy, Debug)]
pub struct Column {
    pub name: &'static str,
    pub kind: Kind,
    pub required: bool,
}

pub const fn col(name: &'static str, kind: Kind, required: bool) -> Column {
    Column {
        name,
        kind,
        required,
    }
}

fn schema(columns: &[Column]) -> String {
    let mut s = String::from("message chronograph {\n");
    for c in columns {
        let rep = if c.required { "REQUIRED" } else { "OPTIONAL" };
        let line = match c.kind {
            Kind::Str => format!("  {rep} BYTE_ARRAY {} (UTF8);\n", c.name),
            Kind::Int => format!("  {rep} INT64 {};\n", c.name),
            Kind::Float => format!("  {rep} DOUBLE {};\n", c.name),
            Kind::StrList => format!(
                "  {rep} group {} (LIST) {{ REPEATED group list {{ REQUIRED BYTE_ARRAY element (UTF8); }} }}\n",
                c.name
            ),
            Kind::IntList => format!(
                "  {rep} group {} (LIST) {{ REPEATED group list {{ REQUIRED INT64 element; }} }}\n",
                c.name
            ),
        };
        s.push_str(&line);
    }
    s.push('}');
    s
}

/// The values, definition and repetition levels of one column over `rows` (`None` levels for
/// a required scalar column, which has none).
struct Levels<T> {
    values: Vec<T>,
    defs: Vec<i16>,
    reps: Vec<i16>,
}

impl<T> Levels<T> {
    fn new() -> Self {
        Levels {
            values: Vec::new(),
            defs: Vec::new(),
            reps: Vec::new(),
        }
    }
}

/// Spreads one column's values over levels: a scalar is defined (1) or null (0); a list is
/// null (0), empty (1) or one entry per element (2), the first of a row at repetition 0.
fn levels<T>(
    column: &Column,
    cells: impl Iterator<Item = Value>,
    each: impl Fn(&Value) -> Option<T>,
) -> Result<Levels<T>, String> {
    let mut out = Levels::new();
    let list = matches!(column.kind, Kind::StrList | Kind::IntList);
    for (row, cell) in cells.enumerate() {
        let wrong = || {
            format!(
                "column `{}`, row {row}: {cell} is not a {:?}",
                column.name, column.kind
            )
        };
        if cell.is_null() {
            if column.required {
                return Err(format!(
                    "column `{}`, row {row}: null in a required column",
                    column.name
                ));
            }
            out.defs.push(0);
            out.reps.push(0);
            continue;
        }
        if list {
            let elements = cell.as_array().ok_or_else(wrong)?;
            let base = i16::from(!column.required);
            if elements.is_empty() {
                out.defs.push(base);
                out.reps.push(0);
            }
            for (i, e) in elements.iter().enumerate() {
                out.values.push(each(e).ok_or_else(wrong)?);
                out.defs.push(base + 1);
                out.reps.push(i16::from(i > 0));
            }
        } else {
            out.values.push(each(&cell).ok_or_else(wrong)?);
            out.defs.push(1);
            out.reps.push(0);
        }
    }
    Ok(out)
}

/// Writes `rows` (one JSON value per column, in `columns` order) to a parquet file.
pub fn write(path: &Path, columns: &[Column], rows: &[Vec<Value>]) -> Result<(), String> {
    let schema = Arc::new(parse_message_type(&schema(columns)).map_err(|e| e.to_string())?);
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(3).map_err(|e| e.to_string())?,
        ))
        .set_created_by("chronograph export".into())
        .build();
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut writer =
        SerializedFileWriter::new(file, schema, Arc::new(props)).map_err(|e| e.to_string())?;
    for group in rows.chunks(ROW_GROUP) {
        let mut rg = writer.next_row_group().map_err(|e| e.to_string())?;
        let mut index = 0;
        while let Some(mut writer) = rg.next_column().map_err(|e| e.to_string())? {
            let column = &columns[index];
            let cells = group.iter().map(|r| r[index].clone());
            let scalar_required =
                column.required && matches!(column.kind, Kind::Str | Kind::Int | Kind::Float);
            let list = matches!(column.kind, Kind::StrList | Kind::IntList);
            macro_rules! put {
                ($ty:ty, $conv:expr) => {{
                    let l = levels(column, cells, $conv)?;
                    let (defs, reps) = if scalar_required {
                        (None, None)
                    } else if list {
                        (Some(&l.defs[..]), Some(&l.reps[..]))
                    } else {
                        (Some(&l.defs[..]), None)
                    };
                    writer
                        .typed::<$ty>()
                        .write_batch(&l.values, defs, reps)
                        .map_err(|e| e.to_string())?;
                }};
            }
            match column.kind {
                Kind::Str | Kind::StrList => put!(ByteArrayType, |v: &Value| v
                    .as_str()
                    .map(|s| ByteArray::from(s.as_bytes().to_vec()))),
                Kind::Int | Kind::IntList => put!(Int64Type, Value::as_i64),
                Kind::Float => put!(DoubleType, Value::as_f64),
            }
            writer.close().map_err(|e| e.to_string())?;
            index += 1;
        }
        rg.close().map_err(|e| e.to_string())?;
    }
    writer.close().map_err(|e| e.to_string())?;
    Ok(())
}

/// What a binary cell that is not UTF-8 reads as, for `read` to refuse.
const NOT_UTF8: &str = "\u{0}chronograph: not UTF-8\u{0}";

fn contains_not_utf8(v: &Value) -> bool {
    match v {
        Value::String(s) => s == NOT_UTF8,
        Value::Array(a) => a.iter().any(contains_not_utf8),
        Value::Object(o) => o.values().any(contains_not_utf8),
        _ => false,
    }
}

fn field_value(field: &Field) -> Value {
    match field {
        Field::Null => Value::Null,
        Field::Bool(b) => Value::Bool(*b),
        Field::Byte(n) => Value::from(*n),
        Field::Short(n) => Value::from(*n),
        Field::Int(n) => Value::from(*n),
        Field::Long(n) => Value::from(*n),
        Field::UByte(n) => Value::from(*n),
        Field::UShort(n) => Value::from(*n),
        Field::UInt(n) => Value::from(*n),
        Field::ULong(n) => Value::from(*n),
        // NaN and infinities are kept as text, which a record then refuses by name, instead of
        // a null that would drop the field without a word.
        Field::Float(x) => serde_json::Number::from_f64(f64::from(*x))
            .map_or_else(|| Value::String(x.to_string()), Value::Number),
        Field::Double(x) => serde_json::Number::from_f64(*x)
            .map_or_else(|| Value::String(x.to_string()), Value::Number),
        Field::Str(s) => Value::String(s.clone()),
        // Binary cells must hold UTF-8 text: anything else is refused by `read`, never
        // mended into U+FFFD.
        Field::Bytes(b) => match std::str::from_utf8(b.data()) {
            Ok(text) => Value::String(text.to_owned()),
            Err(_) => Value::String(NOT_UTF8.to_owned()),
        },
        Field::ListInternal(list) => {
            Value::Array(list.elements().iter().map(field_value).collect())
        }
        Field::Group(row) => Value::Object(
            row.get_column_iter()
                .map(|(k, v)| (k.clone(), field_value(v)))
                .collect(),
        ),
        // Decimals, dates, times and maps are in no table of ours; such a column reads as
        // its text, which a record then refuses by name.
        other => Value::String(other.to_string()),
    }
}

/// Reads every row of a parquet file as a JSON object keyed by column name (whatever wrote
/// it: this crate, pyarrow or `datasets`). A file the parquet reader cannot take, even one
/// that makes it panic, is an error naming the file, never a crash.
pub fn read(path: &Path) -> Result<Vec<Map<String, Value>>, String> {
    std::panic::catch_unwind(|| read_rows(path))
        .unwrap_or_else(|_| Err("not a parquet file this reader can take".into()))
        .map_err(
            |e| match e.split_once("Disabled feature at compile time: ") {
                Some((_, codec)) => format!(
                    "is compressed with {codec}, which chronograph does not read: rewrite it with \
                 compression=\"zstd\", \"snappy\", \"gzip\" or \"lz4\" (pyarrow's \
                 `write_table(..., compression=\"zstd\")`)"
                ),
                None => e,
            },
        )
}

fn read_rows(path: &Path) -> Result<Vec<Map<String, Value>>, String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let reader = SerializedFileReader::new(file).map_err(|e| e.to_string())?;
    let mut rows = Vec::new();
    for row in reader.get_row_iter(None).map_err(|e| e.to_string())? {
        let row = row.map_err(|e| e.to_string())?;
        let values: Map<String, Value> = row
            .get_column_iter()
            .map(|(k, v)| (k.clone(), field_value(v)))
            .collect();
        if let Some((column, _)) = values.iter().find(|(_, v)| contains_not_utf8(v)) {
            return Err(format!(
                "row {}: column `{column}` is not UTF-8 text",
                rows.len()
            ));
        }
        rows.push(values);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn every_kind_reads_back_as_written_nulls_and_empty_lists_included() {
        let columns = [
            col("id", Kind::Str, true),
            col("note", Kind::Str, false),
            col("n", Kind::Int, true),
            col("x", Kind::Float, false),
            col("words", Kind::StrList, false),
            col("sizes", Kind::IntList, false),
            col("frames", Kind::StrList, true),
        ];
        let rows: Vec<Vec<Value>> = (0..2500)
            .map(|i| {
                vec![
                    json!(format!("r{i}")),
                    if i % 3 == 0 {
                        Value::Null
                    } else {
                        json!("ü ∅")
                    },
                    json!(i),
                    if i % 2 == 0 {
                        json!(0.1 * i as f64)
                    } else {
                        Value::Null
                    },
                    match i % 3 {
                        0 => Value::Null,
                        1 => json!([]),
                        _ => json!(["a", "b", "c"]),
                    },
                    if i % 5 == 0 {
                        Value::Null
                    } else {
                        json!([1920, 1080])
                    },
                    if i % 2 == 0 {
                        json!([])
                    } else {
                        json!(["f0", "f1"])
                    },
                ]
            })
            .collect();
        let dir = std::env::temp_dir().join(format!("cg-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.parquet");
        write(&path, &columns, &rows).unwrap();
        let back = read(&path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(back.len(), rows.len());
        for (row, got) in rows.iter().zip(&back) {
            for (c, v) in columns.iter().zip(row) {
                assert_eq!(&got[c.name], v, "column {}", c.name);
            }
        }
    }

    #[test]
    fn a_file_that_is_not_parquet_is_an_error() {
        let path =
            std::env::temp_dir().join(format!("cg-table-bad-{}.parquet", std::process::id()));
        std::fs::write(&path, b"PAR1 not really PAR1").unwrap();
        assert!(read(&path).is_err());
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn a_null_in_a_required_column_is_named() {
        let columns = [col("id", Kind::Str, true)];
        let path =
            std::env::temp_dir().join(format!("cg-table-null-{}.parquet", std::process::id()));
        let e = write(&path, &columns, &[vec![Value::Null]]).unwrap_err();
        let _ = std::fs::remove_file(&path);
        assert!(e.contains("column `id`, row 0"), "{e}");
    }
}
