"""The test suite's own scheduling helpers (tests/conftest.py): which tests share a worker,
and which start first."""

from types import SimpleNamespace

from conftest import long_tests_first, xdist_groups


class FakeItem:
    """What the helpers read of a pytest item: its markers, module and fixtures."""

    def __init__(self, name, long=False, fixtures=(), module="m"):
        self.name, self._long = name, long
        self.module = SimpleNamespace(__name__=module)
        defs = [SimpleNamespace(scope=scope, baseid="tests") for _, scope in fixtures]
        self._fixtureinfo = SimpleNamespace(name2fixturedefs={
            fixture: [d] for (fixture, _), d in zip(fixtures, defs)})

    def get_closest_marker(self, name):
        return object() if name == "long" and self._long else None


def test_long_tests_move_to_the_front_and_the_rest_keep_their_order():
    items = [FakeItem("a"), FakeItem("b", long=True), FakeItem("c"), FakeItem("d", long=True)]
    long_tests_first(items)
    assert [i.name for i in items] == ["b", "d", "a", "c"]


def test_tests_linked_by_shared_fixtures_form_one_group():
    items = [FakeItem("a", fixtures=[("quick", "session")]),
             FakeItem("b", fixtures=[("quick", "session"), ("table", "module")]),
             FakeItem("c", fixtures=[("table", "module")]),
             FakeItem("d", fixtures=[("tmp", "function")]),
             FakeItem("e")]
    groups = xdist_groups(items)
    assert groups[0] == groups[1] == groups[2] is not None
    assert groups[3] is None and groups[4] is None
