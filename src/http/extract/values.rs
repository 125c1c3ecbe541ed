//! Counting the JSON values of a body before it is parsed: a body of short values grows many
//! times its size in memory once parsed, so one that holds more values than its size allows is
//! refused first, in one pass over its bytes.

use crate::error::Error;

/// The least bytes a JSON body spends on each value it holds. A parsed value takes some 30 to
/// 100 bytes of memory, so a body of short values (`[1,1,1,…]`, two bytes each) grew 35-fold
/// when parsed: 62 MB became 2.4 GB, and 60 KB of gzip did the same. Traces and records spend
/// some 20 to 30 bytes a value; one value per 8 bytes bounds a parsed body to a few times its
/// size.
pub const BYTES_PER_VALUE: usize = 8;

/// Refuses a body that holds more JSON values than `BYTES_PER_VALUE` allows (counted before
/// parsing, in one pass: the commas outside strings, which separate them; nesting is the
/// parser's to bound, at 127 levels).
pub(super) fn check_values(bytes: &[u8]) -> Result<(), Error> {
    let allowed = (bytes.len() / BYTES_PER_VALUE).max(1 << 16);
    let (mut values, mut in_string, mut escaped) = (1usize, false, false);
    for &b in bytes {
        if in_string {
            match (escaped, b) {
                (true, _) => escaped = false,
                (false, b'\\') => escaped = true,
                (false, b'"') => in_string = false,
                _ => {}
            }
        } else {
            match b {
                b'"' => in_string = true,
                b',' => values += 1,
                _ => {}
            }
        }
    }
    if values > allowed {
        return Err(Error::LimitExceeded(format!(
            "the body holds about {values} JSON values in {} bytes; at most one value per \
             {BYTES_PER_VALUE} bytes is read",
            bytes.len()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::json_body;

    #[test]
    fn a_body_of_short_values_is_refused_before_it_is_parsed() {
        let numbers = format!("[{}1]", "1,".repeat(1 << 17));
        assert!(json_body(numbers.as_bytes()).is_err());
        // The same count inside a string is one value.
        let text = format!("[\"{}\"]", "1,".repeat(1 << 17));
        assert!(json_body(text.as_bytes()).is_ok());
        let escaped = format!("[\"\\\"{}\"]", "1,".repeat(1 << 17));
        assert!(json_body(escaped.as_bytes()).is_ok());
    }
}
