"""toolsub rank and toolsub train as a user runs them: a new action trained from clouds on
disk, rankings in every format, the errors users make, the HTML page in a real browser, and
the README's walkthrough."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from factories import scio_text, write_ply
from toolsub.cli import main
from toolsub.features.steps import SCIO_WAVELENGTHS

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def box(rng, size, n=500):
    return (rng.uniform(-0.5, 0.5, (n, 3)) * np.array(size)).astype(np.float32)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """Folders of long sticks (suit "stir") and cubes (do not), candidate clouds, and a SCiO
    export of the candidates (sticks are metal, cubes foam) and of training readings."""
    root = tmp_path_factory.mktemp("world")
    # The module's ESF cache of its own (a test counts its files; other modules' tests run
    # beside these), kept for the module's tests.
    patch = pytest.MonkeyPatch()
    patch.setenv("TOOLSUB_CACHE", str(root / "cache"))
    rng = np.random.default_rng(0)
    for i in range(6):
        write_ply(root / "good" / f"stick_{i}.ply", box(rng, (4, 0.4, 0.4)))
        write_ply(root / "bad" / f"cube_{i}.ply", box(rng, (1, 1, 1)))
    names = ["long_a", "long_b", "cube_a", "cube_b"]
    for name in names:
        write_ply(root / "candidates" / f"{name}.ply",
                  box(rng, (4, 0.5, 0.4) if name.startswith("long") else (1, 1.1, 1)))
    ramp = (SCIO_WAVELENGTHS - 740) / 330

    def reading(metal):
        return 0.4 + (0.3 if metal else -0.2) * ramp + rng.normal(0, 1e-3, 331)

    materials = ["metal", "metal", "foam", "foam"]
    (root / "scans.csv").write_text(scio_text(names, materials, np.array(
        [reading(m == "metal") for m in materials])))
    train_materials = ["metal"] * 6 + ["foam"] * 6
    (root / "train_scans.csv").write_text(scio_text(
        [f"r{i}" for i in range(12)], train_materials,
        np.array([reading(m == "metal") for m in train_materials])))
    models = root / "models"
    assert main(["train", "--action", "stir", "--suitable", str(root / "good"),
                 "--unsuitable", str(root / "bad"), "--spectra", str(root / "train_scans.csv"),
                 "--materials", "metal", "-o", str(models), "--no-estimate",
                 "--method", "paper", "--schedule", "quick"]) == 0
    # The paper's network on ESF (the ranking tests below were written on its scores; the
    # default method is trained in test_train_estimate.py, and so is the estimate, which here
    # would cost 5 fits); the quick schedule (a few epochs) learns sticks from cubes, which is
    # all these tests ask of it.
    yield root
    patch.undo()


def rank_args(world, *extra):
    return ["rank", "--action", "stir", "--models", str(world / "models"),
            str(world / "candidates"), "--spectra", str(world / "scans.csv"), *extra]


@pytest.mark.slow
def test_train_adds_the_action_and_rank_puts_sticks_first(world, capsys):
    manifest = json.loads((world / "models" / "manifest.json").read_text())
    assert {(e["action"], e["modality"]) for e in manifest["models"]} == \
        {("stir", "shape"), ("stir", "material")}
    assert main(rank_args(world)) == 0
    table = capsys.readouterr().out
    order = re.findall(r"^\s+\d+\s+(\S+)", table, re.M)
    assert set(order[:2]) == {"long_a", "long_b"} and set(order[2:]) == {"cube_a", "cube_b"}
    assert "shape x material" in table


@pytest.mark.slow
def test_json_is_the_documented_schema(world, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(rank_args(world, "--format", "json", "-o", str(out), "--top", "3")) == 0
    data = json.loads(out.read_text())
    assert data["schema"] == "toolsub.ranking" and data["version"] == 1
    assert data["action"] == "stir" and len(data["candidates"]) == 3
    first = data["candidates"][0]
    assert set(first) == {"rank", "name", "combined", "shape", "material", "basis"}
    assert first["rank"] == 1 and first["name"].startswith("long")
    assert first["combined"] == pytest.approx(first["shape"] * first["material"], rel=1e-4)
    assert data["provenance"]["shape"]["features"] == {"kind": "esf", "seed": 0, "draws": 8}
    assert data["provenance"]["material"]["training_data"]["materials"] == ["metal"]
    # Trained with --schedule quick: recorded, and the ranking says not to rely on it.
    assert data["provenance"]["shape"]["training_data"]["schedule"] == "quick"
    assert [n["note"] for n in data["notes"]] == [
        "the shape and material model of 'stir' trained with --schedule quick (a few epochs, "
        "a check of the data): train again with the fast or paper schedule before relying on it"]


@pytest.mark.slow
def test_esf_draws_are_averaged_when_asked_and_recorded(world, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(rank_args(world, "--format", "json", "-o", str(out), "--esf-draws", "4")) == 0
    data = json.loads(out.read_text())
    assert data["provenance"]["shape"]["features"] == {"kind": "esf", "seed": 0, "draws": 4}
    assert data["candidates"][0]["name"].startswith("long")
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        main(rank_args(world, "--esf-draws", "0"))
    assert exit_info.value.code == 2
    assert "draws must be from 1 to 64, not 0" in capsys.readouterr().err


@pytest.mark.slow
def test_a_second_training_reuses_the_esf_cache_and_adds_an_action(world, tmp_path):
    cache = world / "cache" / "esf"
    before = len(list(cache.glob("*.npy")))
    # --esf-draws as the default (8): the same descriptors as the first training, cached.
    assert main(["train", "--action", "roll", "--suitable", str(world / "bad"), "--unsuitable",
                 str(world / "good"), "-o", str(world / "models"), "--method", "paper",
                 "--esf-draws", "8", "--no-estimate", "--schedule", "quick"]) == 0
    assert len(list(cache.glob("*.npy"))) == before   # the same clouds: nothing recomputed
    manifest = json.loads((world / "models" / "manifest.json").read_text())
    assert {e["action"] for e in manifest["models"]} == {"stir", "roll"}
    assert all(e["features"].get("draws") == 8 for e in manifest["models"]
               if e["modality"] == "shape")


def test_quick_in_the_environment_is_train_s_default_schedule_and_is_said(world, tmp_path,
                                                                          capsys, monkeypatch):
    from toolsub.train import default_schedule

    monkeypatch.setenv("QUICK", "0")
    assert default_schedule() == "fast"
    monkeypatch.setenv("QUICK", "1")
    assert default_schedule() == "quick"
    assert main(["train", "--action", "roll", "--suitable", str(world / "bad"), "--unsuitable",
                 str(world / "good"), "-o", str(tmp_path / "m"), "--no-estimate",
                 "--method", "paper"]) == 0
    assert "QUICK is set: the shape network trained with the quick schedule" in \
        capsys.readouterr().err
    manifest = json.loads((tmp_path / "m" / "manifest.json").read_text())
    assert manifest["models"][0]["training_data"]["schedule"] == "quick"
    # Asked for by name (--schedule wins over QUICK), it is not remarked on.
    assert main(["train", "--action", "roll", "--suitable", str(world / "bad"), "--unsuitable",
                 str(world / "good"), "-o", str(tmp_path / "m"), "--no-estimate",
                 "--method", "paper", "--schedule", "quick"]) == 0
    assert "QUICK is set" not in capsys.readouterr().err


@pytest.mark.slow
def test_candidates_without_readings_and_bad_clouds(world, tmp_path, capsys):
    folder = tmp_path / "cands"
    shutil.copytree(world / "candidates", folder)
    write_ply(folder / "extra.ply", box(np.random.default_rng(5), (4, 0.4, 0.4)))
    (folder / "broken.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nend_header\n")
    code = main(["rank", "--action", "stir", "--models", str(world / "models"), str(folder),
                 "--spectra", str(world / "scans.csv")])
    captured = capsys.readouterr()
    assert code == 2
    assert "extra" in captured.out and "shape only" in captured.out
    assert "broken" not in captured.out
    assert f"toolsub: {folder / 'broken.ply'}:" in captured.err
    assert "1 of 6 candidates could not be read" in captured.err
    assert "no reading for 'extra'" in captured.err and "Traceback" not in captured.err


@pytest.mark.parametrize("args, message", [
    (["--action", "dig"], "no model for action 'dig'; it has"),
    (["--top", "9"], "--top 9: there are 4 candidates"),
    (["-o", "/nonexistent/folder/out.txt"], "does not exist"),
])
@pytest.mark.slow
def test_user_errors_are_one_line_and_exit_2(world, capsys, args, message):
    base = rank_args(world)
    if args[0] == "--action":
        base[2] = args[1]
        args = []
    assert main(base + args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_spectra_of_another_length_and_duplicate_names(world, tmp_path, capsys):
    short = tmp_path / "short.csv"
    short.write_text(scio_text(["long_a"], ["metal"], np.full((1, 300), 0.5)))
    assert main(rank_args(world)[:-1] + [str(short)]) == 2
    assert "300" in capsys.readouterr().err
    twins = tmp_path / "twins"
    (twins / "a").mkdir(parents=True)
    (twins / "b").mkdir()
    for sub in ("a", "b"):
        shutil.copy(world / "candidates" / "long_a.ply", twins / sub / "long_a.ply")
    assert main(["rank", "--action", "stir", "--models", str(world / "models"),
                 str(twins / "a"), str(twins / "b")]) == 2
    assert "also" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["rank", "--action", "stir", "--models", str(world / "models"), str(empty)]) == 2
    assert "no .ply files" in capsys.readouterr().err


@pytest.mark.slow
def test_an_output_that_fails_leaves_nothing_behind(world, tmp_path):
    target = tmp_path / "out.html"
    target.mkdir()
    assert main(rank_args(world, "--format", "html", "-o", str(target))) == 2
    assert list(tmp_path.iterdir()) == [target] and not list(target.iterdir())


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                    reason="Debian's chromium is not installed here (make setup installs it)")
@pytest.mark.slow
def test_html_report_in_headless_chromium(world, tmp_path):
    from playwright.sync_api import sync_playwright

    page_file = tmp_path / "report.html"
    assert main(rank_args(world, "--format", "html", "-o", str(page_file))) == 0
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run"])
        page = browser.new_page(viewport={"width": 1000, "height": 800})
        requests = []
        page.on("request", lambda r: requests.append(r.url))
        page.goto(page_file.as_uri())
        rows = page.locator("tr.candidate")
        names = [rows.nth(i).get_attribute("data-name") for i in range(rows.count())]
        widths = page.evaluate("Array.from(document.querySelectorAll('td.thumb img'))"
                               ".map(i => i.complete ? i.naturalWidth : 0)")
        page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
        browser.close()
    assert names[:2] and set(names[:2]) == {"long_a", "long_b"} and len(names) == 4
    assert len(widths) == 4 and min(widths) > 0                  # every thumbnail decoded
    assert all(u.startswith(("file:", "data:")) for u in requests)  # no network
    assert (tmp_path / "report.png").stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.long
@pytest.mark.data
def test_the_walkthrough_of_the_docs_runs(tmp_path):
    """Every command of the block as written, with QUICK=1 as the experiments' QUICK runs
    have it: ``toolsub train`` takes the quick schedule (a few epochs a fit, and says so), so
    the test checks the commands, their options and their outputs, not a minute and a half of
    fits; the fast schedule's own paths (validation split, early stopping) are tested in
    tests/test_training_loop.py and tests/test_models.py."""
    text = (ROOT / "docs" / "using.md").read_text()
    block = re.search(r"<!-- walkthrough -->\s*```sh\n(.*?)```", text, re.S).group(1)
    (tmp_path / "data").symlink_to(ROOT / "data")
    env = {**os.environ, "QUICK": "1", "PATH": f"{Path(sys.executable).parent}{os.pathsep}"
           f"{os.environ['PATH']}"}
    out = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    # The default shape method is no network: only the material network took the schedule.
    assert "QUICK is set: the material network trained with the quick schedule" in out.stderr
    trained = json.loads((tmp_path / "my-models" / "manifest.json").read_text())["models"]
    assert {m["modality"]: m["training_data"].get("schedule") for m in trained} == \
        {"shape": None, "material": "quick"}
    assert "ladle" in json.loads((tmp_path / "my-models" / "manifest.json").read_text()
                                 )["models"][0]["action"]
    ranked = re.findall(r"^\s+\d+\s+(\S+)", out.stdout, re.M)
    assert len(ranked) == 5
    assert (tmp_path / "ladle.html").read_text().count('class="candidate"') == 30
    scoop = json.loads((tmp_path / "scoop.json").read_text())
    assert len(scoop["candidates"]) == 30 and scoop["notes"] == []
