"""toolsub.results: the layout of a results folder, written down once."""

import ast
import json
from pathlib import Path

import pandas as pd

import toolsub
from toolsub import results

PACKAGE = Path(toolsub.__file__).parent
# (figures: docs/figures is the docs' folder, not a run's)
LAYOUT_NAMES = {results.RUN_RECORD, results.SUMMARY, results.MODELS}


def test_a_run_s_files_are_found_and_read_where_the_runs_write_them(tmp_path):
    folder = tmp_path / "exp1"
    (folder / "shape").mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({"seed": 3}))
    pd.DataFrame({"action": ["cut"], "accuracy": [0.5]}).to_csv(folder / "summary.csv",
                                                                 index=False)
    pd.DataFrame({"x": [1, 2]}).to_csv(folder / "shape" / "scores.csv", index=False)
    assert results.run_folder(tmp_path, "exp1") == folder
    assert results.run_file(tmp_path, "exp1", "shape", "scores.csv") == \
        folder / "shape" / "scores.csv"
    assert results.models_folder(str(tmp_path), "exp1") == folder / "models"
    assert results.figures_folder(tmp_path) == tmp_path / "figures"
    assert results.read_run(tmp_path, "exp1") == {"seed": 3}
    assert results.read_table(tmp_path, "exp1")["accuracy"].tolist() == [0.5]
    assert results.read_table(tmp_path, "exp1", "shape", "scores.csv")["x"].tolist() == [1, 2]


def test_no_other_module_joins_the_layout_s_names_onto_a_path():
    """``folder / "run.json"`` anywhere but toolsub/results.py is the layout written twice."""
    joins = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path == PACKAGE / "results.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div) and \
                    isinstance(node.right, ast.Constant) and node.right.value in LAYOUT_NAMES:
                joins.append(f"{path.relative_to(PACKAGE)}:{node.lineno} / {node.right.value!r}")
    assert joins == []
