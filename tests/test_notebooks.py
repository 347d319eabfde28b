"""The notebooks: every one executed headless on a QUICK results folder (the report built on
the figures they draw), found through the documented folder, free of method names, and
JupyterLab (`make notebooks`) serving them."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from toolsub.experiments.figures import paper_methods
from toolsub.runs import notebooks as figures
from toolsub.errors import ToolsubError
from toolsub.experiments import methods

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
PNG = b"\x89PNG\r\n\x1a\n"


def code_cells(name: str) -> list[str]:
    notebook = json.loads((NOTEBOOKS / f"{name}.ipynb").read_text())
    return ["".join(c["source"]) for c in notebook["cells"] if c["cell_type"] == "code"]


def test_every_notebook_is_executed_and_says_what_it_reads():
    on_disk = {p.stem for p in NOTEBOOKS.glob("*.ipynb")}
    assert set(figures.FIGURE_NOTEBOOKS) == on_disk
    assert set(figures.NOTEBOOK_INPUTS) == on_disk
    assert figures.NOTEBOOK_INPUTS["superquadrics"].data == ("point_clouds",)


def test_no_notebook_spells_a_method_its_label_or_colour():
    """Methods, sources, labels and colours come from the registry; a notebook chooses what
    to show by the registry's attributes."""
    quoted = {f'"{m.name}"' for m in methods.all_methods()} | \
        {f"'{m.name}'" for m in methods.all_methods()} | \
        {f'"{s.name}"' for s in methods.sources(every=True)}
    spelled = {m.label for m in methods.all_methods()} | \
        {s.label for s in methods.sources(every=True)} | \
        {m.colour for m in methods.all_methods()}
    for name in figures.FIGURE_NOTEBOOKS:
        for source in code_cells(name):
            assert not [q for q in quoted if q in source], (name, source)
            assert not [s for s in spelled if s in source], (name, source)


def test_the_notebook_folder_is_the_documented_one(tmp_path, monkeypatch):
    monkeypatch.setenv("TOOLSUB_NOTEBOOKS", str(NOTEBOOKS))
    assert figures.notebook_folder() == NOTEBOOKS
    monkeypatch.delenv("TOOLSUB_NOTEBOOKS")
    monkeypatch.chdir(ROOT)
    assert figures.notebook_folder() == Path.cwd() / "notebooks"
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ToolsubError, match="set TOOLSUB_NOTEBOOKS"):
        figures.notebook_folder()
    monkeypatch.setenv("TOOLSUB_NOTEBOOKS", str(tmp_path / "nowhere"))
    with pytest.raises(ToolsubError, match=r"nowhere \(from \$TOOLSUB_NOTEBOOKS\)"):
        figures.notebook_folder()


def test_ready_notebooks_says_which_target_writes_what_is_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(tmp_path / "no-data"))
    runnable, missing = figures.ready_notebooks(tmp_path)
    assert runnable == []
    assert "run `make exp1`" in missing["fig5_shape_accuracy"]
    assert "point_clouds: run `make data`" in missing["superquadrics"]


@pytest.mark.slow
@pytest.mark.data
def test_the_notebooks_execute_on_the_results_and_the_report_builds(quick_results, tmp_path,
                                                                   monkeypatch):
    from toolsub.runs.report import build, key_figures

    quick, _ = quick_results
    results = tmp_path / "results"  # a copy: the figures are added to it, not to the fixture's
    for part in ("exp1", "exp2", "exp3", "real_objects", "ablation", "household"):
        shutil.copytree(quick / part, results / part)
    monkeypatch.setenv("TOOLSUB_NOTEBOOKS", str(NOTEBOOKS))
    assert figures.ready_notebooks(results) == (list(figures.FIGURE_NOTEBOOKS), {})
    started = time.perf_counter()
    written = figures.run_notebooks(results, results / "figures")
    print(f"{len(figures.FIGURE_NOTEBOOKS)} notebooks in {time.perf_counter() - started:.1f} s")
    names = {p.name for p in written}
    assert {"fig5_shape_accuracy_clean.png", "fig6_hardest_easiest_paper.png",
            "fig7_material_accuracy.png", "fig8_material_shares_published.png",
            "fig10_rankings.png"} <= names
    assert {"robust_exp3.png", "robust_exp1_clean.png", "robust_views_scoop_51.png",
            "ablation_effects.png", "ablation_best_of_n.png", "superquadrics.png",
            "household_views.png", "household_labels.png"} <= names
    assert {f"fig8_material_shares_{m}.png" for m in paper_methods("exp2")} <= names
    for path in written:
        assert path.read_bytes()[:8] == PNG
    report = build(results)
    # The README's block and (once split) the details page hold the tables between them.
    text = report.readme + getattr(report, "details", "")
    assert "296 of 348" in text and "QUICK" in report.readme
    assert "Dual NN, stable ESF + simulated views (toolsub)" in report.readme
    assert "### Training fidelity: the experiment-1 ablation" in text
    assert "Computed on " in report.readme   # the machine: CPU, BLAS kernel, TensorFlow
    assert "| dropout at scoring | mean of 30 passes | 2 |" in text
    for name in key_figures():  # every key figure drawn by a notebook, and linked
        assert f"![{name}](docs/figures/{name})" in report.readme
    assert "| 85.0 % | 85.1 % |" in report.reproduction  # released material networks, paper


# --- make notebooks: JupyterLab on the notebooks ---------------------------------------------

def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_make_notebooks_starts_jupyterlab_on_the_environment_and_the_results():
    recipe = subprocess.run(["make", "-n", "-o", ".venv/.installed", "notebooks"], cwd=ROOT,
                            capture_output=True, text=True, timeout=30, check=True).stdout
    assert ".venv/bin/jupyter lab" in recipe
    assert f'TOOLSUB_RESULTS="{ROOT / "results"}"' in recipe
    assert f'--ServerApp.root_dir="{NOTEBOOKS}"' in recipe
    listed = subprocess.run(["make", "help"], cwd=ROOT, capture_output=True, text=True,
                            timeout=30, check=True).stdout
    assert "make notebooks" in listed


@pytest.mark.slow
def test_jupyterlab_serves_the_notebooks(tmp_path):
    """JupyterLab headless on a free loopback port with a token, its configuration and
    runtime files in a temporary folder: the server answers and lists the notebooks."""
    pytest.importorskip("jupyterlab")
    port, token = free_port(), os.urandom(16).hex()
    config = tmp_path / "config"
    config.mkdir()
    # Nothing to fetch from outside: no news feed, no update check, no extension index.
    (config / "jupyter_server_config.json").write_text(json.dumps({"LabApp": {
        "news_url": None, "check_for_updates_class": "jupyterlab.NeverCheckForUpdate",
        "extension_manager": "readonly"}}))
    env = {**os.environ, "JUPYTER_CONFIG_DIR": str(config),
           "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime"),
           "JUPYTER_DATA_DIR": str(tmp_path / "data"),
           "JUPYTERLAB_SETTINGS_DIR": str(tmp_path / "settings"),
           "JUPYTERLAB_WORKSPACES_DIR": str(tmp_path / "workspaces"),
           "TOOLSUB_RESULTS": str(tmp_path / "results"), "TOOLSUB_NOTEBOOKS": str(NOTEBOOKS)}
    command = [sys.executable, "-m", "jupyterlab", "--no-browser", "--ServerApp.ip=127.0.0.1",
               f"--ServerApp.port={port}", "--ServerApp.port_retries=0",
               f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={NOTEBOOKS}"] + \
        (["--allow-root"] if os.geteuid() == 0 else [])
    log = tmp_path / "jupyterlab.log"
    # Only loopback: no proxy between the test and the server.
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    base = f"http://127.0.0.1:{port}"

    def get(path: str, method: str = "GET"):
        request = urllib.request.Request(base + path, method=method,
                                         headers={"Authorization": f"token {token}"})
        with opener.open(request, timeout=5) as response:
            return json.loads(response.read() or b"null")

    with open(log, "wb") as out:
        server = subprocess.Popen(command, env=env, stdout=out, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, cwd=tmp_path)
    try:
        status, deadline = None, time.monotonic() + 60
        while status is None and time.monotonic() < deadline:
            assert server.poll() is None, log.read_text()[-3000:]
            try:
                status = get("/api/status")
            except (urllib.error.URLError, ConnectionError, OSError):
                time.sleep(0.25)
        assert status is not None, "no answer in 60 s:\n" + log.read_text()[-3000:]
        assert "started" in status
        listing = get("/api/contents/")
        listed = {item["name"] for item in listing["content"] if item["type"] == "notebook"}
        assert {f"{name}.ipynb" for name in figures.FIGURE_NOTEBOOKS} <= listed
        with pytest.raises(urllib.error.HTTPError, match="403"):  # the token is needed
            with opener.open(base + "/api/contents/", timeout=5):
                pass
        get("/api/shutdown", method="POST")
        server.wait(timeout=20)
    finally:
        if server.poll() is None:
            server.send_signal(signal.SIGTERM)
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait(timeout=10)
    assert server.returncode == 0, log.read_text()[-3000:]
