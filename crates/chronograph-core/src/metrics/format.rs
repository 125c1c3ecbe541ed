//! The format reward (docs/metrics.md § The format reward): the wrapper (c1), at least one state
//! (c2), integer indices running k, k+1, … from 0 or 1 (c3), and one action fewer than states (c4).

use super::completion::PredTrace;

/// The four checks of one prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FormatChecks {
    pub wrapper: bool,
    pub has_state: bool,
    pub indices: bool,
    pub action_count: bool,
}

/// Indices run k, k+1, … in array order with k in {0, 1}; an empty list passes.
fn indices_run(indices: impl Iterator<Item = (bool, Option<u64>)>) -> bool {
    let mut expected: Option<u64> = None;
    for (is_integer, index) in indices {
        let Some(index) = index.filter(|_| is_integer) else {
            return false;
        };
        match expected {
            None if index <= 1 => {}
            None => return false,
            Some(e) if e == index => {}
            Some(_) => return false,
        }
        expected = index.checked_add(1);
    }
    true
}

/// Runs the checks; `trace` is `None` when the wrapper failed.
pub fn checks(trace: Option<&PredTrace<'_>>) -> FormatChecks {
    match trace {
        None => FormatChecks {
            wrapper: false,
            has_state: false,
            indices: false,
            action_count: false,
        },
        Some(t) => FormatChecks {
            wrapper: true,
            has_state: !t.states.is_empty(),
            indices: indices_run(t.states.iter().map(|s| (s.has_integer_index, s.index)))
                && indices_run(t.actions.iter().map(|a| (a.has_integer_index, a.index))),
            action_count: t.actions.len() + 1 == t.states.len(),
        },
    }
}

/// `format = 0` if c1 fails, else `(1 + c2 + c3 + c4) / 4`.
pub fn format_reward(c: FormatChecks) -> f64 {
    if !c.wrapper {
        return 0.0;
    }
    let n = |b: bool| if b { 1.0 } else { 0.0 };
    (1.0 + n(c.has_state) + n(c.indices) + n(c.action_count)) / 4.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::completion::read_trace;

    fn format_of(doc: &str) -> f64 {
        let v: serde_json::Value = serde_json::from_str(doc).unwrap();
        format_reward(checks(read_trace(&v).as_ref()))
    }

    #[test]
    fn each_check() {
        assert_eq!(format_reward(checks(None)), 0.0);
        let two = r#"{"states": [{"index": 0}, {"index": 1}], "actions": [{"index": 0}]}"#;
        assert_eq!(format_of(two), 1.0);
        // c2 and c4 fail on no states (c3 passes on empty lists).
        assert_eq!(format_of(r#"{"states": []}"#), 0.5);
        // c3: indices from 1, actions from their own k.
        assert_eq!(
            format_of(r#"{"states": [{"index": 1}, {"index": 2}], "actions": [{"index": 0}]}"#),
            1.0
        );
        assert_eq!(
            format_of(r#"{"states": [{"index": 0}, {"index": 1}], "actions": [{"index": 1}]}"#),
            1.0
        );
        assert_eq!(
            format_of(r#"{"states": [{"index": 2}, {"index": 3}], "actions": [{"index": 0}]}"#),
            0.75
        );
        assert_eq!(
            format_of(r#"{"states": [{"index": 0}, {"index": 1.0}], "actions": [{"index": 0}]}"#),
            0.75
        );
        assert_eq!(
            format_of(r#"{"states": [{"index": 0}, {"index": 2}], "actions": [{"index": 0}]}"#),
            0.75
        );
        assert_eq!(
            format_of(r#"{"states": [{"index": 0}, {}], "actions": [{"index": 0}]}"#),
            0.75
        );
        // c4: one action fewer than states.
        assert_eq!(
            format_of(r#"{"states": [{"index": 0}, {"index": 1}], "actions": []}"#),
            0.75
        );
    }
}
