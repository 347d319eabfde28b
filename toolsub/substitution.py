"""Rank candidate objects for an action: the library behind ``toolsub rank``.

>>> from toolsub.substitution import load_candidates, rank
>>> from toolsub import published
>>> models = published.model_set()                      # load once ...
>>> found = load_candidates(["my_objects/"], spectra="scans.csv")
>>> ranking = rank(models, "scoop", found)             # ... rank many candidate sets
>>> print(ranking.to_table()); ranking.to_json(); ranking.to_html()

Candidates are PLY clouds (files, or the ``*.ply`` of folders); their name is the file's stem.
A SCiO export gives each its reading, matched by the object name. A cloud that cannot be read
is a *problem*: it is reported (``ranking.problems``) and the others are ranked. A name found in
only one input, or readings without a material model, are *notes* (``ranking.notes``): those
candidates are ranked on shape alone. What makes a ranking meaningless (no candidates,
duplicate names, spectra of the wrong length or on another wavelength grid) raises
:class:`~toolsub.errors.ToolsubError`.

**Ties.** Networks saturate (the released scoop networks put a dozen real objects at 1.000), so
a ranking says which candidates it cannot tell apart. The order is the computed one: best
combined score first, equal scores in input order, unscored candidates last (a stable sort,
so the same inputs always give the same order). Candidates next to each other in that order
are *tied* when the log-odds of their combined scores, ``log(c / (1 - c))``, differ by less
than :data:`TIE_LOGIT_TOLERANCE` (0.1), or are equal (two scores of exactly 1); ties chain, so a
tie group is a run of candidates with no step of 0.1 or more inside it, and unscored candidates
form one group. Tied candidates share a rank (the first position of their group: 1, 1, 1, 4),
are marked in every format, and :meth:`Ranking.summary` says in one line how many share the top
score. Why 0.1: odds within 10.5 % of each other, at most 2.5 percentage points near 0.5 and far
less near 0 and 1, below the spread that the ESF draw alone gives a score (a mean SD of 0.011 to
0.035 across seeds, docs/benchmarks.md), so nothing called a tie is a difference a user should
act on; and between groups every step is at least 0.1, so the log-odds shown with two decimals
always order the groups as computed.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolsub import __version__
from toolsub.errors import ToolsubError
from toolsub.features.steps import ESF_KIND
from toolsub.io.files import ply_files
from toolsub.io.text import printable
from toolsub.modelset import ModelSet
from toolsub.plots import cloud_png
from toolsub.toolmodel import Candidate, CandidateScores

#: Version of the JSON that ``toolsub rank --format json`` writes (its schema: docs/using.md).
JSON_SCHEMA_VERSION = 1
#: Neighbours in the ranking whose combined log-odds differ by less than this are tied (see
#: the module's docstring for why 0.1).
TIE_LOGIT_TOLERANCE = 0.1
#: The keys of a candidate in the JSON (version 1); ties are described beside them.
JSON_CANDIDATE_KEYS = ("rank", "name", "combined", "shape", "material", "basis")


@dataclass
class LoadedCandidates:
    """Candidates read from disk, the clouds for pictures, and what went wrong on the way."""

    candidates: list[Candidate]
    clouds: dict[str, np.ndarray] = field(default_factory=dict)
    problems: list[tuple[str, str]] = field(default_factory=list)   # (file, what failed)
    notes: list[tuple[str, str]] = field(default_factory=list)      # (file, what it means)
    spectra_file: str | None = None


def load_candidates(inputs: Sequence[str | os.PathLike], spectra: str | os.PathLike | None = None
                    ) -> LoadedCandidates:
    """Read the clouds (and the readings: a SCiO export or a plain spectra table, matched by
    name to the clouds' file stems) into candidates named by file stem."""
    from toolsub.features.esf import validate_cloud
    from toolsub.io.ply import read_points
    from toolsub.io.readings import read_readings

    files = ply_files(inputs)
    seen: dict[str, Path] = {}
    for path in files:
        if path.stem in seen:
            raise ToolsubError(f"{path}: the candidate name {path.stem!r} is also "
                               f"{seen[path.stem]}; rename one (names are file stems)")
        seen[path.stem] = path
    loaded = LoadedCandidates([], spectra_file=None if spectra is None else os.fspath(spectra))
    readings: dict[str, np.ndarray] = {}
    wavelengths = None
    if spectra is not None:
        scans = read_readings(spectra)   # a SCiO export or a plain spectra table
        wavelengths = scans.wavelengths
        for name, spectrum in zip(scans.objects, scans.spectra):
            if name in readings:
                raise ToolsubError(f"{spectra}: object {name!r} has more than one reading; "
                                   f"keep one per candidate")
            readings[name] = spectrum
        unmatched = sorted(set(readings) - set(seen))
        if unmatched:
            shown = ", ".join(unmatched[:5]) + (f" and {len(unmatched) - 5} more"
                                                 if len(unmatched) > 5 else "")
            loaded.notes.append((os.fspath(spectra), f"{len(unmatched)} readings match no "
                                                     f"candidate cloud ({shown}): ignored"))
    for name, path in seen.items():
        try:
            points = validate_cloud(read_points(path), str(path))
        except ValueError as exc:  # the reader's DataFormatError, ESF's CloudError
            loaded.problems.append((str(path), problem_text(exc, path)))
            continue
        except MemoryError:
            loaded.problems.append((str(path), "too large to read into this machine's memory"))
            continue
        spectrum = readings.get(name)
        if spectra is not None and spectrum is None:
            loaded.notes.append((str(path), f"no reading for {name!r} in {spectra}: ranked "
                                            f"on shape alone"))
        loaded.candidates.append(Candidate(name, points=points, spectrum=spectrum,
                                           wavelengths=None if spectrum is None
                                           else wavelengths))
        loaded.clouds[name] = points
    return loaded


def problem_text(exc: Exception, path) -> str:
    """An error's message without the file name (and line) it would repeat: the caller
    prints the file first."""
    line = getattr(exc, "line", None)
    problem = getattr(exc, "problem", None)
    if problem is not None and getattr(exc, "path", None) == str(path):
        field = getattr(exc, "field", None)
        where = ", ".join(p for p in (f"line {line}" if line is not None else None,
                                      f"field {field!r}" if field is not None else None) if p)
        return f"{where}: {problem}" if where else problem
    text = str(exc)
    for lead in (f"{path}: ", f"{path}, "):
        if text.startswith(lead):
            return text[len(lead):]
    return text


def _json_text(name: str) -> str:
    """A name as JSON can carry it: bytes that were not UTF-8 (surrogate escapes) as
    ``\\xNN``."""
    try:
        name.encode("utf-8")
        return name
    except UnicodeEncodeError:
        return name.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


@dataclass
class Ranking:
    """Candidates in ranking order, with the models that scored them and what went wrong."""

    action: str
    scores: CandidateScores
    models: str
    provenance: dict
    problems: list[tuple[str, str]]
    notes: list[tuple[str, str]]
    top: int | None = None
    clouds: dict[str, np.ndarray] = field(default_factory=dict)

    def groups(self) -> list[list[int]]:
        """Candidate indices in ranking order, cut into tie groups (a group of one: no tie)."""
        return tie_groups(self.scores.combined, self.scores.ranking())

    def rows(self) -> list[dict]:
        """The shown candidates (``top``), best first: ``rank`` (shared by tied candidates),
        ``name``, ``combined`` (full precision: the number the order was computed from),
        ``shape`` and ``material`` (six significant digits), ``basis``, ``logit`` (the
        combined score's log-odds) and ``tied`` (how many share the rank; 1: none)."""
        s = self.scores

        def value(x):  # six significant digits: tiny scores still order the ranking
            return None if np.isnan(x) else float(f"{float(x):.6g}")

        rows = []
        position = 1
        for group in self.groups():
            for i in group:
                rows.append({"rank": position, "name": s.names[i],
                             "combined": None if np.isnan(s.combined[i]) else
                             float(s.combined[i]),
                             "shape": value(s.shape[i]), "material": value(s.material[i]),
                             "basis": s.basis[i], "logit": float(logit(s.combined[i])),
                             "tied": len(group)})
            position += len(group)
        return rows[: self.top]

    def top_tie(self) -> list[int]:
        """The candidates (indices) that share the top score: the first tie group, or none
        when the best candidate is alone or nothing has a score."""
        groups = self.groups()
        first = groups[0] if groups else []
        return first if len(first) > 1 and not np.isnan(self.scores.combined[first[0]]) \
            else []

    def estimate(self) -> dict | None:
        """The shape model's cross-validated estimate (``toolsub train`` records it), or
        None for models that carry none (the released networks)."""
        from toolsub.estimate import ESTIMATE_KEY

        found = self.provenance.get("shape", {}).get("training_data", {}).get(ESTIMATE_KEY)
        return found if isinstance(found, dict) else None

    def summary(self) -> list[tuple[str, str]]:
        """``(kind, line)`` pairs, kind ``"note"`` or ``"warning"``: how many candidates share
        the top score, the model's estimate and a warning when it is weak. Printed under the
        table (on standard error), kept in the JSON (``summary``) and shown on the page."""
        from toolsub.estimate import summary_line, warning_line

        lines = []
        tied = self.top_tie()
        if tied:
            c = self.scores.combined[tied]
            lo, hi = logit(c.min()), logit(c.max())
            spread = f"log-odds {_logit_text(lo)}" if lo == hi else \
                f"log-odds {_logit_text(lo)} to {_logit_text(hi)}"
            lines.append(("note", f"{len(tied)} candidates share the top score "
                                  f"{format_score(float(c.max()))} ({spread}, no step of "
                                  f"{TIE_LOGIT_TOLERANCE} or more between neighbours); the "
                                  f"order among them is not informative"))
        more = sum(len(g) > 1 for g in self.groups()) - bool(tied)
        if more:
            lines.append(("note", f"{more} more group{'s' if more > 1 else ''} of tied "
                                  f"candidates further down (they share a rank, marked)"))
        estimate = self.estimate()
        said = summary_line(estimate, "shape model")
        if said:
            lines.append(("note", f"{self.action}: {said}"))
        warned = warning_line(estimate, "shape", self.action)
        if warned:
            lines.append(("warning", warned))
        return lines

    def to_table(self) -> str:
        cell = format_score

        rows = [{**r, "name": printable(r["name"])} for r in self.rows()]
        width = max([len(r["name"]) for r in rows] + [6])
        # Tied rows keep a bare number in the rank column (scripts read "rank name ...") and
        # say so in the last column.
        lines = [f"action: {printable(self.action)}   models: {printable(self.models)}",
                 f"{'rank':>4}  {'object':<{width}}  {'combined':>8}  {'log-odds':>8}  "
                 f"{'shape':>8}  {'material':>8}  {'basis':<16}  tie"]
        for r in rows:
            tie = f"tied ({r['tied']})" if r["tied"] > 1 else ""
            lines.append(f"{r['rank']:>4}  {r['name']:<{width}}  {cell(r['combined']):>8}  "
                         f"{_logit_text(r['logit']):>8}  {cell(r['shape']):>8}  "
                         f"{cell(r['material']):>8}  {r['basis']:<16}  {tie}".rstrip())
        return "\n".join(lines)

    def to_json(self) -> str:
        return json.dumps({
            "schema": "toolsub.ranking", "version": JSON_SCHEMA_VERSION,
            "toolsub": __version__, "action": self.action, "models": _json_text(self.models),
            "provenance": self.provenance,
            "candidates": [{**{k: r[k] for k in JSON_CANDIDATE_KEYS},
                            "name": _json_text(r["name"])} for r in self.rows()],
            "ties": self._ties_json(),
            "estimate": self.estimate(),
            "summary": [{"kind": kind, "text": _json_text(line)}
                        for kind, line in self.summary()],
            "problems": [{"source": _json_text(s), "problem": _json_text(p)}
                         for s, p in self.problems],
            "notes": [{"source": _json_text(s), "note": _json_text(n)} for s, n in self.notes]},
            indent=1, sort_keys=False) + "\n"

    def _ties_json(self) -> dict:
        """The tie rule and every group of two or more candidates, for the JSON."""
        s = self.scores
        groups, position = [], 1
        for group in self.groups():
            if len(group) > 1:
                scores = [None if np.isnan(s.combined[i]) else float(s.combined[i])
                          for i in group]
                groups.append({"rank": position, "tied": len(group),
                               "names": [_json_text(s.names[i]) for i in group],
                               "combined": [scores[-1], scores[0]]})
            position += len(group)
        return {"rule": f"neighbours whose combined log-odds differ by less than "
                        f"{TIE_LOGIT_TOLERANCE} (or are equal) share a rank; unscored "
                        f"candidates are one group",
                "logit_tolerance": TIE_LOGIT_TOLERANCE, "top": len(self.top_tie()) or 1,
                "groups": groups}

    def to_html(self) -> str:
        """One self-contained page (pictures inline, no network): each candidate's cloud
        beside its scores, the action, the models and their provenance."""
        rows = []
        esc = _html_text
        for r in self.rows():
            picture = cloud_png(self.clouds.get(r["name"]))
            r = {**r, "name": printable(r["name"])}
            image = (f'<img alt="{esc(r["name"])}" src="data:image/png;base64,'
                     f'{picture}">') if picture else "<span>(no cloud)</span>"

            def cell(x):
                return "&ndash;" if x is None else format_score(x)

            tied = r["tied"] > 1
            tie = f"tied ({r['tied']})" if tied else ""
            rows.append(
                f'<tr class="candidate" data-name="{esc(r["name"])}" '
                f'data-rank="{r["rank"]}" data-tied="{r["tied"]}">'
                f'<td class="rank{" tied" if tied else ""}">{r["rank"]}{"=" if tied else ""}'
                f'</td>'
                f'<td class="thumb">{image}</td>'
                f'<td class="name">{esc(r["name"])}</td>'
                f'<td>{cell(r["combined"])}</td><td>{_logit_text(r["logit"])}</td>'
                f'<td>{cell(r["shape"])}</td>'
                f'<td>{cell(r["material"])}</td><td>{html.escape(r["basis"])}</td>'
                f'<td class="tie">{tie}</td></tr>')
        problems = "".join(f"<li><code>{esc(s)}</code>: {esc(p)}</li>"
                           for s, p in self.problems + self.notes)
        provenance = html.escape(json.dumps(self.provenance, indent=1))
        summary = "".join(f'<p class="{kind}">{"Warning: " if kind == "warning" else ""}'
                          f'{esc(line)}</p>' for kind, line in self.summary())
        return _PAGE.format(action=esc(self.action), models=esc(self.models),
                            version=__version__, rows="\n".join(rows), summary=summary,
                            problems=f"<h2>Problems and notes</h2><ul>{problems}</ul>"
                            if problems else "", provenance=provenance)


def _html_text(text: str) -> str:
    """Text for the page: escaped for HTML, control characters and bytes that were not UTF-8
    written visibly (the page is UTF-8)."""
    return html.escape(printable(text))


def logit(p: float) -> float:
    """The log-odds ``log(p / (1 - p))`` of a score: +inf at 1, -inf at 0, NaN stays NaN.
    Scores that print as 1.000 still differ here (the heads work in float64)."""
    p = float(p)
    if np.isnan(p):
        return float("nan")
    with np.errstate(divide="ignore"):
        return float(np.log(p) - np.log1p(-p))


def tie_groups(combined: np.ndarray, order: Sequence[int],
               tolerance: float = TIE_LOGIT_TOLERANCE) -> list[list[int]]:
    """``order`` (candidate indices, best first) cut into runs of tied candidates: a
    candidate joins the run of the one before it when their log-odds differ by less than
    ``tolerance`` or are equal (both 1, say), or when neither has a score."""
    groups: list[list[int]] = []
    previous = None
    for i in order:
        value = logit(combined[i])
        if groups and _tied(previous, value, tolerance):
            groups[-1].append(i)
        else:
            groups.append([i])
        previous = value
    return groups


def _tied(a: float, b: float, tolerance: float) -> bool:
    if np.isnan(a) or np.isnan(b):
        return bool(np.isnan(a) and np.isnan(b))
    return a == b or abs(a - b) < tolerance


def _logit_text(x: float | None) -> str:
    """Log-odds with two decimals (groups are at least 0.1 apart, so this shows their
    order); "inf" for a score of exactly 1, "-" for none."""
    if x is None or np.isnan(x):
        return "-"
    return f"{x:.2f}" if np.isfinite(x) else ("inf" if x > 0 else "-inf")


def format_score(x: float | None) -> str:
    """Three decimals, or two significant digits below 0.001 (scores saturate near 0 and 1,
    and the order among tiny scores is still the ranking's)."""
    if x is None:
        return "-"
    return f"{x:.3f}" if x == 0 or x >= 0.001 else f"{x:.1e}"


def rank(models: ModelSet, action: str, loaded: LoadedCandidates, top: int | None = None,
         n_jobs: int = 1, models_name: str = "", esf_draws: int | None = None) -> Ranking:
    """Score ``loaded`` candidates with ``models[action]`` and rank them; ``esf_draws``
    overrides the number of ESF draws the shape model averages (default: its own)."""
    model = models[action]
    name = models_name or models.name
    if esf_draws is not None:
        step = model.shape.step if model.shape is not None else None
        if step is None or step.kind != ESF_KIND:
            # An option that would change nothing is refused rather than ignored.
            raise ToolsubError(
                f"--esf-draws: the {action!r} model of {name} "
                + (f"computes {step.kind!r} features, not ESF alone" if step is not None
                   else "has no shape model")
                + "; the option applies to ESF models (the published networks, a model set "
                "from toolsub train --method paper): leave it out")
        model = model.with_esf_draws(esf_draws)
    if not loaded.candidates:
        raise ToolsubError("no candidates to rank" + (
            f" ({len(loaded.problems)} inputs had problems)" if loaded.problems else ""))
    if top is not None and not 1 <= top <= len(loaded.candidates):
        raise ToolsubError(f"--top {top}: there are {len(loaded.candidates)} candidates; give "
                           f"a number from 1 to {len(loaded.candidates)}")
    notes = list(loaded.notes)
    if model.material is None and any(c.has_material for c in loaded.candidates):
        notes.append((name, f"no material model for {model.action!r}: readings are not used"))
    quick = [m for m in ("shape", "material") if (part := getattr(model, m)) is not None
             and part.training_data.get("schedule") == "quick"]
    if quick:
        notes.append((name, f"the {' and '.join(quick)} model of {model.action!r} trained with "
                            f"--schedule quick (a few epochs, a check of the data): train "
                            f"again with the fast or paper schedule before relying on it"))
    scores = model.score(loaded.candidates, n_jobs=n_jobs)
    unscored = [n for n, b in zip(scores.names, scores.basis) if b == "none"]
    if unscored:
        notes.append((name, f"{len(unscored)} candidates have no score (no shape model for "
                            f"{model.action!r} and no reading): ranked last"))
    provenance = {m: {"scorer": part.scorer.kind, "features": part.step.to_meta(),
                      "training_data": part.training_data}
                  for m in ("shape", "material") if (part := getattr(model, m)) is not None}
    for part in provenance.values():  # the wavelength list is long and says little here
        part["features"] = {k: v for k, v in part["features"].items() if k != "wavelengths"}
    return Ranking(model.action, scores, name, provenance,
                   list(loaded.problems), notes, top, loaded.clouds)


_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>toolsub: candidates for {action}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; color: #222; }}
table {{ border-collapse: collapse; }}
td, th {{ border-bottom: 1px solid #ddd; padding: 4px 10px; text-align: right; }}
td.name, th.name {{ text-align: left; font-weight: bold; }}
td.thumb img {{ width: 112px; height: 112px; }}
pre {{ background: #f6f6f6; padding: 1em; font-size: 11px; }}
td.rank.tied, td.tie {{ color: #a05a00; }}
p.warning {{ color: #a00000; font-weight: bold; }}
</style></head><body>
<h1>Substitutes for <em>{action}</em></h1>
<p>Models: <code>{models}</code>, toolsub {version}. Combined = shape &times; material;
a candidate without a spectrometer reading is ranked on shape alone. Log-odds =
log(combined / (1 &minus; combined)); neighbours less than 0.1 apart in it are tied: they share
a rank (marked =) and their order is not informative.</p>
{summary}
<table id="ranking"><thead><tr><th>rank</th><th>cloud</th><th class="name">object</th>
<th>combined</th><th>log-odds</th><th>shape</th><th>material</th><th>basis</th><th>tie</th>
</tr></thead>
<tbody>
{rows}
</tbody></table>
{problems}
<h2>Provenance of the models</h2><pre>{provenance}</pre>
</body></html>
"""
