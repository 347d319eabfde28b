import pytest

from toolsub import actions
from toolsub.errors import DataFormatError, UnknownActionError


def test_paper_table():
    assert actions.ACTIONS == ("cut", "flip", "hit", "poke", "rake", "scoop")
    assert actions.suitable_materials("hit") == {"wood", "metal"}
    assert actions.suitable_materials("rake") == {"wood", "metal"}  # see docs/authors-data.md
    assert actions.suitable_materials(" Poke ") == {"plastic", "metal"}
    assert all("paper" not in actions.suitable_materials(a) for a in actions.ACTIONS)


def test_unknown_action_lists_the_known_ones():
    with pytest.raises(UnknownActionError, match="unknown action 'dig'.*cut, flip, hit"):
        actions.check_action("dig")


def test_user_table(tmp_path):
    path = tmp_path / "mine.csv"
    path.write_text("# my actions\naction,glass,steel\nstir,1,1\npry,0,1\n")
    table = actions.load_action_table(path)
    assert table.actions == ("stir", "pry") and table.suits["pry"] == {"steel"}


@pytest.mark.parametrize("text, problem", [
    ("", "empty"),
    ("verb,wood\n", "header must be"),
    ("action,wood\nhit,2\n", "0 or 1"),
    ("action,wood\nhit,1,1\n", "3 cells"),
    ("action,wood\nhit,1\nhit,0\n", "twice"),
])
def test_malformed_tables(tmp_path, text, problem):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(DataFormatError, match=problem):
        actions.load_action_table(path)


def test_labels_and_suitable_answer_from_the_table():
    table = actions.default_table()
    assert table.suitable("hit", "wood") and not table.suitable(" HIT ", "foam")
    labels = table.labels("hit", ["wood", "foam", "metal", "unknown"])
    assert labels.dtype.kind == "i" and labels.tolist() == [1, 0, 1, 0]
    assert table.labels("hit", []).tolist() == []
    assert actions.suitability_labels(["glass", "wood"], {"glass"}).tolist() == [1, 0]
    with pytest.raises(UnknownActionError):
        table.labels("dig", ["wood"])
