"""The text helpers of toolsub.io.text that the readers of toolsub's own tables share."""

from toolsub.io.text import read_commented_csv, read_commented_frame, uncommented_lines

TABLE = "# a comment\n  # an indented one\n\nname,count\nx,1\n\ny,2\n"


def test_comment_and_blank_lines_are_skipped_with_their_numbers_kept():
    assert uncommented_lines(TABLE) == [(4, "name,count"), (5, "x,1"), (7, "y,2")]


def test_a_commented_csv_reads_as_dicts_and_as_a_typed_frame():
    assert read_commented_csv(TABLE) == [{"name": "x", "count": "1"},
                                         {"name": "y", "count": "2"}]
    frame = read_commented_frame(TABLE)
    assert list(frame.columns) == ["name", "count"] and frame["count"].tolist() == [1, 2]
    assert read_commented_csv("# only a comment\n") == []
