"""Chemometric preprocessing of spectra as a material feature step: a declared chain of named,
fixed transforms (chemotools), saved as JSON with the model that was trained on its output.

>>> step = ChemometricStep(SCIO_WAVELENGTHS, chain=("snv", "sg1"))
>>> step.kind                                  # 'spectrum-chemometric:snv+sg1(w=11,p=2)'
>>> features = step(spectra, wavelengths)      # Features(step.kind, (n, 331))
>>> ChemometricStep.from_meta(step.to_meta()) == step
True

A chain entry is a name (``"snv"``) or an object naming it and its parameters
(``{"name": "sg1", "window": 15, "polyorder": 3}``). The names:

``derivative``  toolsub's forward first derivative per nm (the paper's input, as
                :class:`~toolsub.features.steps.DerivativeStep` makes it)
``snv``         standard normal variate: each spectrum minus its mean, over its deviation
                (chemotools ``StandardNormalVariate``)
``sg0``, ``sg1``, ``sg2``
                Savitzky-Golay smoothing, first and second derivative per band
                (chemotools ``SavitzkyGolay``; ``window`` odd, ``polyorder`` < ``window``)

Every transform works on each spectrum alone and learns nothing from data (no reference
spectrum, hence no MSC): one spectrum is transformed as it would be in a batch, and the step is
wholly described by its JSON. The step's ``kind`` names its chain, so a scorer trained on one
chain refuses features of another (:class:`~toolsub.toolmodel.ModalityModel` checks it).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.features.spectra import first_derivative
from toolsub.features.steps import DerivativeStep, Features

FAMILY = "spectrum-chemometric"
#: Transforms a chain may hold, and the Savitzky-Golay derivative order of each ``sg`` name.
_SAVGOL_DERIV = {"sg0": 0, "sg1": 1, "sg2": 2}
PREPROCESS_NAMES = ("derivative", "snv", *_SAVGOL_DERIV)
#: Window and polynomial order of a Savitzky-Golay entry that gives none: 11 bands (11 nm on
#: the SCiO grid) with a quadratic (a cubic for the second derivative, which needs order >= 2
#: and is noisier).
SAVGOL_DEFAULTS = {"sg0": (11, 2), "sg1": (11, 2), "sg2": (15, 3)}
#: At most this many transforms in a chain, and this wide a window (a model file is input).
MAX_CHAIN = 8
MAX_WINDOW = 101


@dataclass(frozen=True)
class Preprocess:
    """One named transform of a chain (see the module's table); ``window`` and ``polyorder``
    only for the Savitzky-Golay names."""

    name: str
    window: int | None = None
    polyorder: int | None = None

    def __post_init__(self):
        if self.name not in PREPROCESS_NAMES:
            raise ValueError(f"unknown preprocessing step {self.name!r}; the steps are "
                             f"{', '.join(PREPROCESS_NAMES)}")
        if self.name not in _SAVGOL_DERIV:
            if self.window is not None or self.polyorder is not None:
                raise ValueError(f"{self.name!r} takes no window or polynomial order")
            return
        window, order = SAVGOL_DEFAULTS[self.name]
        window = _whole(self.window if self.window is not None else window, "window")
        order = _whole(self.polyorder if self.polyorder is not None else order, "polyorder")
        if window % 2 == 0 or not 3 <= window <= MAX_WINDOW:
            raise ValueError(f"a Savitzky-Golay window must be odd, 3 to {MAX_WINDOW}, not "
                             f"{window}")
        if not _SAVGOL_DERIV[self.name] <= order < window:
            raise ValueError(f"{self.name!r} needs a polynomial order from "
                             f"{_SAVGOL_DERIV[self.name]} to window - 1, not {order}")
        object.__setattr__(self, "window", window)
        object.__setattr__(self, "polyorder", order)

    @classmethod
    def parse(cls, entry) -> Preprocess:
        """From a name or a ``{"name", "window", "polyorder"}`` object (extra keys refused)."""
        if isinstance(entry, Preprocess):
            return entry
        if isinstance(entry, str):
            return cls(entry)
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise ValueError(f"a preprocessing step is a name or an object with a name, not "
                             f"{type(entry).__name__}")
        extra = set(entry) - {"name", "window", "polyorder"}
        if extra:
            raise ValueError(f"unknown keys in preprocessing step: {sorted(extra)}")
        return cls(entry["name"], entry.get("window"), entry.get("polyorder"))

    def label(self) -> str:
        return self.name if self.window is None else \
            f"{self.name}(w={self.window},p={self.polyorder})"

    def to_meta(self) -> dict:
        if self.window is None:
            return {"name": self.name}
        return {"name": self.name, "window": self.window, "polyorder": self.polyorder}

    def apply(self, x: np.ndarray, wavelengths: np.ndarray) -> np.ndarray:
        """``x`` (n, bands) transformed, row by row."""
        if self.name == "derivative":
            return first_derivative(x, wavelengths)
        # chemotools imports scikit-learn (about a second): only when a spectrum is scored.
        if self.name == "snv":
            from chemotools.scatter import StandardNormalVariate as transform
        else:
            from chemotools.derivative import SavitzkyGolay

            def transform():
                return SavitzkyGolay(window_length=self.window, polyorder=self.polyorder,
                                     deriv=_SAVGOL_DERIV[self.name], mode="nearest")
        with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
            # A flat spectrum makes SNV warn and return NaN: the caller's check says so.
            warnings.simplefilter("ignore", UserWarning)
            # fit() learns only the width from these transforms, never a value.
            return transform().fit(x).transform(x)


def chain_of(entries) -> tuple[Preprocess, ...]:
    """A chain from names and/or objects (see :meth:`Preprocess.parse`)."""
    if isinstance(entries, (str, dict, Preprocess)):
        entries = [entries]
    if not isinstance(entries, (list, tuple)) or not 1 <= len(entries) <= MAX_CHAIN:
        raise ValueError(f"a chain is a list of 1 to {MAX_CHAIN} preprocessing steps")
    return tuple(Preprocess.parse(e) for e in entries)


def chain_label(entries) -> str:
    """``"snv+sg1(w=11,p=2)"``: a chain as a short name (it ends the step's kind)."""
    return "+".join(p.label() for p in chain_of(entries))


@dataclass(frozen=True, eq=False)
class ChemometricStep:
    """A chain of chemometric transforms of spectra, on the wavelength grid the model was
    trained on (spectra on another grid are refused, as by ``DerivativeStep``)."""

    wavelengths: np.ndarray
    chain: tuple = ("derivative",)
    modality = "material"
    # Holds the grid and its check: the refusal is DerivativeStep's, word for word.
    _grid: DerivativeStep = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        grid = DerivativeStep(self.wavelengths)
        chain = chain_of(self.chain)
        if any(p.window is not None and p.window > len(grid.wavelengths) for p in chain):
            raise ValueError(f"a Savitzky-Golay window is wider than the "
                             f"{len(grid.wavelengths)} bands")
        steps = np.diff(grid.wavelengths)
        if any(p.window is not None for p in chain) and \
                not np.allclose(steps, steps[0], rtol=0, atol=DerivativeStep.tolerance_nm):
            # Savitzky-Golay works per band, so it assumes evenly spaced bands.
            raise ValueError("Savitzky-Golay steps need evenly spaced wavelengths")
        object.__setattr__(self, "wavelengths", grid.wavelengths)
        object.__setattr__(self, "chain", chain)
        object.__setattr__(self, "_grid", grid)

    @property
    def kind(self) -> str:
        return f"{FAMILY}:{chain_label(self.chain)}"

    def check_grid(self, wavelengths, source: str = "the spectra") -> None:
        self._grid.check_grid(wavelengths, source)

    def __call__(self, spectra: np.ndarray, wavelengths: np.ndarray,
                 source: str = "the spectra") -> Features:
        self.check_grid(wavelengths, source)
        x = np.asarray(spectra, dtype=np.float64)
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != len(self.wavelengths):
            raise DataFormatError(None, f"{source}: shape {x.shape} does not match "
                                        f"{len(self.wavelengths)} bands")
        if not np.isfinite(x).all():
            raise DataFormatError(None, f"{source} hold NaN or infinite values")
        if len(x) == 0:
            return Features(self.kind, np.empty((0, self.width())))
        for p in self.chain:
            x = p.apply(x, self.wavelengths)
            # Checked after each transform: the next one (chemotools) would refuse NaN with a
            # message about imputers, not about the spectrum.
            if not np.isfinite(x).all():
                raise DataFormatError(None, f"{source}: {p.label()} gives NaN or infinite "
                                            f"values (a flat spectrum?)")
        return Features(self.kind, x)

    def __repr__(self) -> str:
        return f"ChemometricStep({chain_label(self.chain)!r}, {self._grid._grid()})"

    def width(self) -> int:
        """Features per spectrum: one per band (every transform keeps the bands)."""
        return len(self.wavelengths)

    def to_meta(self) -> dict:
        return {"kind": self.kind, "chain": [p.to_meta() for p in self.chain],
                "wavelengths": [float(v) for v in self.wavelengths]}

    @classmethod
    def from_meta(cls, meta: dict) -> ChemometricStep:
        """The step :meth:`to_meta` described; ValueError on anything unusable (the meta comes
        from a model file, which may be hostile)."""
        if not isinstance(meta, dict):
            raise ValueError("a feature step is described by an object")
        extra = set(meta) - {"kind", "chain", "wavelengths"}
        if extra:
            raise ValueError(f"unknown keys in the chemometric step: {sorted(extra)}")
        wavelengths = meta.get("wavelengths")
        if not isinstance(wavelengths, list) or \
                not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                        for v in wavelengths):
            raise ValueError("the chemometric step has no usable wavelength list")
        step = cls(np.asarray(wavelengths, dtype=np.float64), chain=meta.get("chain"))
        if meta.get("kind") != step.kind:
            # The kind is what scorers match on: it must be the chain's own.
            raise ValueError(f"the step's kind {meta.get('kind')!r} is not its chain's "
                             f"({step.kind!r})")
        return step

    def __eq__(self, other) -> bool:
        return isinstance(other, ChemometricStep) and self.chain == other.chain and \
            np.array_equal(self.wavelengths, other.wavelengths)

    def __hash__(self) -> int:
        return hash((self.chain, self.wavelengths.tobytes()))


def _whole(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be a whole number, not {value!r}")
    return int(value)
