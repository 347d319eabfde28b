"""The Markdown table helpers the report, the results page and the studies share."""

from toolsub.markdown import table_head, table_row


def test_a_head_aligns_text_left_and_numbers_right():
    assert table_head(["method", "protocol"], ["cut", "scoop"]) == [
        "| method | protocol | cut | scoop |", "|---|---|---:|---:|"]


def test_a_row_writes_any_cell_as_text_between_bars():
    assert table_row(["dual", 3, "50.0 %"]) == "| dual | 3 | 50.0 % |"


def test_a_head_and_its_rows_have_as_many_columns():
    head = table_head(["source"], ("a", "b", "c"))
    row = table_row(["x", 1, 2, 3])
    assert {line.count("|") for line in [*head, row]} == {5}
