"""The household study's objects made in code: seeded meshes of the declared families, and what
the tests of function say of shapes whose answer is known."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh

from toolsub.studies.household import generate
from toolsub.studies.household.containment import held_volume, resting_poses
from toolsub.studies.household.families import FAMILIES, families_markdown
from toolsub.studies.household.labels import (ACTIONS, cross_sections, label_object,
                                              principal_frame, rake as rake_test)

DOCS = Path(__file__).resolve().parent.parent / "docs" / "experiments.md"
HANDLE = {"handle_length": 0.12, "handle_radius": 0.012}


def made(family, **params):
    return trimesh.util.concatenate(generate.BUILDERS[family](params))


def revolved(profile):
    return trimesh.creation.revolve(np.asarray(profile, float), sections=48)


BOWL = [(0, 0), (0.07, 0), (0.07, 0.05), (0.067, 0.05), (0.067, 0.003), (0, 0.003)]


def test_object_k_of_a_family_depends_on_the_seed_family_and_k_alone():
    few, more = generate.generate(7, seed=3), generate.generate(21, seed=3)
    assert [o.name for o in more[:7]] == [o.name for o in few]
    for a, b in zip(few, more[:7], strict=True):
        assert np.array_equal(a.mesh.vertices, b.mesh.vertices) and a.params == b.params
    other = generate.make_object("open_container", 0, seed=4)
    assert other.params != few[0].params
    assert {o.family for o in few} == set(FAMILIES) == set(generate.BUILDERS)
    with pytest.raises(ValueError, match="unknown families.*'bowl'"):
        generate.generate(3, families=["bowl"])


def test_drawn_sizes_are_metres_within_the_declared_ranges():
    family = FAMILIES["open_container"]
    for k in range(20):
        cup = generate.make_object("open_container", k, seed=0)
        low, high = family.ranges["radius"]
        assert low <= cup.params["radius"] <= high
        assert cup.mesh.extents[2] >= cup.params["depth"] - 1e-9
        assert cup.params["plan"] in family.choices["plan"]
    tines = [generate.make_object("tined_body", k).params["tines"] for k in range(40)]
    assert min(tines) >= 2 and max(tines) <= 14 and len(set(tines)) > 5


def test_the_docs_declare_the_families_the_code_draws_from():
    text = DOCS.read_text(encoding="utf-8")
    start, end = "<!-- household-families -->\n", "\n<!-- /household-families -->"
    assert text[text.index(start) + len(start):text.index(end)] == families_markdown()


def test_a_bowl_holds_its_inner_volume_and_a_plate_or_a_closed_box_nothing():
    inner = np.pi * 0.067 ** 2 * 0.047
    assert held_volume(revolved(BOWL)) == pytest.approx(inner, rel=0.06)
    # A wall thinner than a cell of the grid still holds the water in.
    thin = revolved([(0, 0), (0.05, 0), (0.05, 0.04), (0.0496, 0.04), (0.0496, 0.002),
                     (0, 0.002)])
    assert held_volume(thin) == pytest.approx(np.pi * 0.0496 ** 2 * 0.038, rel=0.08)
    assert held_volume(revolved([(0, 0), (0.12, 0), (0.12, 0.004), (0, 0.004)])) < 1e-9
    box = trimesh.creation.box((0.1, 0.06, 0.05))
    box.apply_translation((0, 0, 0.025))
    assert held_volume(box) < 1e-9
    upside_down = revolved(BOWL)
    upside_down.apply_transform(trimesh.transformations.rotation_matrix(np.pi, (1, 0, 0)))
    assert held_volume(upside_down) < 1e-9
    # A bottomless ring holds nothing: the table is no floor.
    ring = revolved([(0.04, 0), (0.05, 0), (0.05, 0.04), (0.04, 0.04)])
    assert held_volume(ring) < 1e-9


def test_a_bowl_rests_upright_or_upside_down():
    poses = resting_poses(revolved(BOWL), least=0.1)
    assert len(poses) == 2 and sum(p for _, p in poses) > 0.5
    held = sorted(held_volume(posed) for posed, _ in poses)
    assert held[0] < 1e-9 and held[1] > 1e-4
    for posed, _ in poses:
        assert posed.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)


def test_a_fork_has_four_tines_and_a_rake_ten():
    fork = made("tined_body", tines=4, tine_length=0.05, tine_width=0.002, gap=0.004,
                arrangement="end", **HANDLE)
    rake = made("tined_body", tines=10, tine_length=0.06, tine_width=0.004, gap=0.012,
                arrangement="across", handle_length=0.6, handle_radius=0.012)
    for mesh, tines, rakes in ((fork, 4, False), (rake, 10, True)):
        centre, axes, lengths = principal_frame(mesh)
        measured = rake_test(cross_sections(mesh, centre, axes), lengths)
        assert measured["prongs"] == tines and measured["suits"] is rakes


KNOWN = {  # shape -> the actions it suits (by the declared rules)
    "bowl": (lambda: revolved(BOWL), {"scoop", "hit"}),
    "plate": (lambda: revolved([(0, 0), (0.12, 0), (0.12, 0.004), (0, 0.004)]), {"flip"}),
    "box": (lambda: made("compact_closed", kind="box", length=0.1, width=0.06, height=0.05,
                         neck=0.02), {"hit"}),
    "knife": (lambda: made("blade", length=0.15, width=0.03, spine=0.003, edge=0.0002,
                           with_handle=True, with_pointed=True, **HANDLE), {"cut", "poke"}),
    "skewer": (lambda: made("pointed_body", length=0.2, radius=0.0015, tip=0.01,
                            with_handle=False, **HANDLE), {"poke"}),
    "hammer": (lambda: made("head_on_handle", head_length=0.1, head_width=0.03, head="box",
                            handle_length=0.25, handle_radius=0.012), {"hit", "rake"}),
    "turner": (lambda: made("flat_sheet", length=0.1, width=0.07, thickness=0.002, rim=0.01,
                            plan="rectangular", with_rim=False, with_handle=True, **HANDLE),
               {"flip", "rake"}),
}


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_known_shapes_get_the_labels_their_physics_gives(name):
    build, suits = KNOWN[name]
    labels = label_object(build())
    assert {a for a in ACTIONS if labels[a]} == suits


def test_the_docs_declare_the_thresholds_the_tests_use():
    from toolsub.studies.household.labels import rules_markdown

    text = DOCS.read_text(encoding="utf-8")
    start, end = "<!-- household-rules -->\n", "\n<!-- /household-rules -->"
    assert text[text.index(start) + len(start):text.index(end)] == rules_markdown()


# --- the simulated camera ---------------------------------------------------------------------

from toolsub.features.clouds import principal_axes  # noqa: E402
from toolsub.studies.household.rig import Rig, rig_from_scans, view  # noqa: E402

TILTED = Rig(up=tuple(np.array([0.05, -0.2, -1.0]) / np.linalg.norm([0.05, -0.2, -1.0])),
             centre=(0.02, -0.15, 1.1), pixel=0.002, noise=0.0008)


def test_a_view_is_in_metres_in_the_camera_frame_with_up_kept():
    plate = revolved([(0, 0), (0.1, 0), (0.1, 0.004), (0, 0.004)])
    points = view(plate, TILTED, seed=1)
    assert np.array_equal(points, view(plate, TILTED, seed=1))
    assert not np.array_equal(points, view(plate, TILTED, seed=2))
    assert np.linalg.norm(points.mean(axis=0) - TILTED.centre) < 0.01
    normal = principal_axes(points - points.mean(axis=0))[1][:, 2]
    assert abs(normal @ np.asarray(TILTED.up)) > np.cos(np.radians(2))
    # A 20 cm disc seen from 1.1 m through 2 mrad pixels: about its area in pixels.
    footprint = np.pi * 0.1 ** 2 / (1.1 * 0.002) ** 2 * abs(TILTED.up[2])
    assert 0.85 * footprint < len(points) < 1.1 * footprint


def test_the_camera_sees_the_top_of_a_box_not_its_bottom():
    box = trimesh.creation.box((0.1, 0.06, 0.05))
    box.apply_translation((0, 0, 0.025))
    level = Rig(up=(0.0, 0.0, -1.0), centre=(0.0, 0.0, 1.0), pixel=0.002, noise=0.0)
    points = view(box, level, seed=0)
    # Looking down the table's normal, the top (the nearest face) hides the rest.
    top = points[:, 2].min()
    assert np.mean(points[:, 2] > top + 0.002) < 0.002


def test_the_rig_is_read_back_from_scans_it_made():
    scans = [view(made("flat_sheet", length=0.2, width=w, thickness=0.003, rim=0.01,
                       plan="rectangular", with_rim=False, with_handle=False, **HANDLE),
                  TILTED, seed=k) for k, w in enumerate((0.08, 0.1, 0.12, 0.15, 0.18))]
    rig = rig_from_scans(scans)
    assert rig.up_source == "scans"
    assert np.degrees(np.arccos(np.clip(np.dot(rig.up, TILTED.up), -1, 1))) < 2.0
    assert np.linalg.norm(np.subtract(rig.centre, TILTED.centre)) < 0.01
    assert rig.pixel == pytest.approx(TILTED.pixel, rel=0.06)
    assert rig.noise == pytest.approx(TILTED.noise, rel=0.2)
    declared = rig_from_scans(scans, up=(0.0, 0.0, -2.0))
    assert declared.up == (0.0, 0.0, -1.0) and declared.up_source == "declared"


# --- the study's run ------------------------------------------------------------------------

def test_an_object_s_record_is_the_same_for_the_same_seed():
    from toolsub.studies.household.run import ACTIONS, columns, object_record

    first = object_record(("tined_body", 3, 5, TILTED, 2))
    again = object_record(("tined_body", 3, 5, TILTED, 2))
    assert np.array_equal(first["rows"], again["rows"]) and first["params"] == again["params"]
    assert first["rows"].shape == (2, len(columns())) and np.isfinite(first["rows"]).all()
    assert set(ACTIONS) <= set(first) and all(first[a] in (0, 1) for a in ACTIONS)
    other = object_record(("tined_body", 3, 6, TILTED, 2))
    assert not np.array_equal(first["rows"], other["rows"])


@pytest.mark.slow
@pytest.mark.data
def test_the_study_runs_and_its_report_reads_what_it_wrote(quick_results):
    from toolsub.studies.household import report, run

    results, logs = quick_results
    assert "wrote" in logs["household"]
    folder = results / "household"
    objects = pd.read_csv(folder / "objects.csv")
    assert len(objects) == run.QUICK_OBJECTS * len(FAMILIES)
    shares = pd.read_csv(folder / "label_shares.csv")
    assert list(shares["family"]) == sorted(FAMILIES) + ["all"]
    summary = pd.read_csv(folder / "summary.csv")
    assert list(summary["learner"]) == list(run.LEARNER_NAMES)
    for metric in ("criterion_hit@1", "hit@1", "hit@5"):
        assert summary[metric].between(0, 1).all()
    assert (summary["hit@1_low"] <= summary["hit@1"]).all()
    assert (summary["hit@1"] <= summary["hit@1_high"]).all()
    scores = pd.read_csv(folder / "scores.csv")
    assert len(scores) == len(run.LEARNER_NAMES) * len(run.ACTIONS) * 30
    assert report.available(results)
    text = report.details(results)
    assert "criterion Hit@1" in text and "generated views" in text and "Chosen by" in text
    assert json.loads((folder / "run.json").read_text())["authors_tools"] > 0


@pytest.mark.slow  # a Keras network trained twice: seconds, the second tier's kind of work
def test_the_point_network_learns_what_separates_and_is_seeded():
    from toolsub.studies.household.pointnet import POINTS, PointNetScorer, view_points

    rng = np.random.default_rng(0)
    up = (0.0, 0.0, 1.0)

    def disc(k):   # flat: 20 cm across, 3 mm thick
        r, t = np.sqrt(rng.uniform(0, 1, 800)) * 0.1, rng.uniform(0, 2 * np.pi, 800)
        return np.column_stack([r * np.cos(t), r * np.sin(t), rng.uniform(0, 0.003, 800)])

    def post(k):   # upright: 3 cm across, 15 cm tall
        t = rng.uniform(0, 2 * np.pi, 800)
        return np.column_stack([0.015 * np.cos(t), 0.015 * np.sin(t), rng.uniform(0, 0.15, 800)])

    X = np.array([view_points(make(k), up, seed=k) for k in range(24) for make in (disc, post)])
    Y = np.tile([[1, 0], [0, 1]], (24, 1))
    assert X.shape == (48, POINTS, 3)
    network = PointNetScorer(("flat", "tall"), seed=1, epochs=15).fit(X[:36], Y[:36])
    scores = network.score(X[36:])
    assert (scores[Y[36:, 0] == 1, 0].min() > scores[Y[36:, 0] == 0, 0].max())
    again = PointNetScorer(("flat", "tall"), seed=1, epochs=15).fit(X[:36], Y[:36])
    assert np.array_equal(scores, again.score(X[36:]))
    with pytest.raises(ValueError, match="takes"):
        PointNetScorer(("flat",), seed=1).fit(X[:, :10], Y[:, :1])


def test_a_data_set_of_other_actions_is_refused_before_any_work():
    from toolsub.errors import ToolsubError
    from toolsub.studies.household.run import ACTIONS, check_actions

    check_actions(list(reversed(ACTIONS)))
    with pytest.raises(ToolsubError, match="this data set's actions are scoop, stir"):
        check_actions(["scoop", "stir"])
