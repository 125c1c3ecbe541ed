//! The escaping of text that reaches a CSV, Markdown or LaTeX export.

use super::csv::csv_field;
use super::latex::latex_escape;
use super::markdown::markdown_cell;

#[test]
fn csv_fields_never_become_formulas() {
    for (name, want) in [
        (
            "=HYPERLINK(\"http://x\")",
            "\"'=HYPERLINK(\"\"http://x\"\")\"",
        ),
        ("+1", "'+1"),
        ("-1", "'-1"),
        ("@SUM(A1)", "'@SUM(A1)"),
        ("\tx", "'\tx"),
        ("a,b", "\"a,b\""),
        ("line\nbreak", "\"line\nbreak\""),
        ("plain 7B", "plain 7B"),
    ] {
        assert_eq!(csv_field(name), want, "{name:?}");
    }
}

#[test]
fn markdown_cells_keep_their_row() {
    assert_eq!(markdown_cell("a|b\nc"), "a\\|b c");
    assert_eq!(
        markdown_cell("<img src=x onerror=alert(1)>"),
        "&lt;img src=x onerror=alert(1)&gt;"
    );
    assert_eq!(markdown_cell("a\\|b"), "a\\\\\\|b");
}

#[test]
fn latex_text_stays_in_its_cell() {
    assert_eq!(latex_escape("a & b\n\nc_1 %"), "a \\& b  c\\_1 \\%");
    assert_eq!(
        latex_escape("\\input{/etc/passwd}"),
        "\\textbackslash{}input\\{/etc/passwd\\}"
    );
    assert_eq!(
        latex_escape("[link](x) <a|b>"),
        "{[}link{]}(x) \\textless{}a\\textbar{}b\\textgreater{}"
    );
}
