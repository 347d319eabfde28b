"""Hyper-parameters of the learned scorers, one frozen config per model and modality.

The defaults are the paper's; every per-action or per-modality difference is a value here,
never a copy of code. Derive variants with ``dataclasses.replace``:

>>> from dataclasses import replace
>>> replace(SHAPE_DUAL, pairing="same-label")      # the released shape script's pairing
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from toolsub.errors import ToolsubError


@dataclass(frozen=True)
class Schedule:
    """How long and how a network is trained.

    ``validation_fraction`` > 0 holds out that share of the training *objects* (never pairs)
    and stops when the validation loss has not improved for ``patience`` epochs, keeping the
    best weights; 0 trains for exactly ``epochs`` epochs.
    """

    epochs: int
    batch_size: int
    learning_rate: float
    validation_fraction: float = 0.0
    patience: int = 0


class UnknownScheduleError(ToolsubError, KeyError):
    """A schedule name that the config does not define."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class Schedules(Mapping):
    """Named schedules: an immutable, hashable mapping (so configs are hashable for real).

    >>> SHAPE_DUAL.schedules["fast"]
    >>> SHAPE_DUAL.schedules["slow"]      # UnknownScheduleError listing "paper", "fast", ...
    """

    __slots__ = ("_items",)

    def __init__(self, items: Mapping[str, Schedule] | None = None, **named: Schedule):
        merged = {**dict(items or {}), **named}
        for name, schedule in merged.items():
            if not isinstance(schedule, Schedule):
                raise TypeError(f"schedule {name!r} is a {type(schedule).__name__}, "
                                f"not a Schedule")
        object.__setattr__(self, "_items", tuple(merged.items()))

    def __setattr__(self, name, value):
        raise AttributeError("Schedules are immutable: build a new one")

    def __getitem__(self, name: str) -> Schedule:
        for key, schedule in self._items:
            if key == name:
                return schedule
        raise UnknownScheduleError(f"unknown schedule {name!r}: the known schedules are "
                                   f"{', '.join(repr(k) for k, _ in self._items)}")

    def __iter__(self) -> Iterator[str]:
        return (key for key, _ in self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        # Equal mappings hash alike whatever their order (a config read back from JSON).
        return hash(frozenset(self._items))

    def __eq__(self, other) -> bool:
        return isinstance(other, Mapping) and dict(self) == dict(other)

    def __repr__(self) -> str:
        return f"Schedules({dict(self._items)!r})"

    def __reduce__(self):  # copy.deepcopy (sklearn.clone) rebuilds it from its items
        return (Schedules, (dict(self._items),))


@dataclass(frozen=True)
class DualConfig:
    """A dual (Siamese) network: a shared base, a distance, a sigmoid head.

    ``distance``: "squared" (the paper's L2 head, shape) or "absolute" (L1 head, material).
    ``pairing``: "paper" (positive only when both examples suit the action) or "same-label"
    (the released shape script: every pair of equal labels is positive).
    ``pairs_per_epoch``: the size of the seeded, balanced pair set drawn from the training
    split (4000 pairs = 40 batches of 100, as in the paper's schedule); drawn once (the
    released scripts) or, with ``redraw_pairs``, anew before every epoch.
    ``l2_head`` is the paper's lambda |w|^2 on the head weights (the paper gives no value);
    ``l2_base`` optionally penalises the base layers too.
    """

    hidden: tuple[int, ...]
    distance: str
    schedules: Schedules
    activation: str = "tanh"
    dropout: float = 0.5
    l2_head: float = 1e-3
    l2_base: float = 0.0
    pairing: str = "paper"
    pairs_per_epoch: int = 4000
    redraw_pairs: bool = False

    def __post_init__(self):
        _freeze(self)
        if self.pairs_per_epoch < 2:
            raise ValueError(f"pairs_per_epoch must be at least 2, not {self.pairs_per_epoch}")
        if self.distance not in ("squared", "absolute"):
            raise ValueError(f"distance must be 'squared' or 'absolute', not {self.distance!r}")
        if self.pairing not in ("paper", "same-label"):
            raise ValueError(f"pairing must be 'paper' or 'same-label', not {self.pairing!r}")


@dataclass(frozen=True)
class SimpleConfig:
    """A plain feed-forward network trained on single examples (the Simple NN baseline), or,
    with ``classes`` > 1, a softmax classifier (the multi-class material baseline)."""

    hidden: tuple[int, ...]
    activation: str
    dropout: float
    schedules: Schedules
    classes: int = 1

    def __post_init__(self):
        _freeze(self)


ACTIVATIONS = ("tanh", "leaky_relu", "sigmoid", "linear")


def _freeze(config) -> None:
    # Accept lists and dicts from callers (and from JSON), store tuples and Schedules.
    object.__setattr__(config, "hidden", tuple(int(h) for h in config.hidden))
    if not config.hidden or min(config.hidden) < 1:
        raise ValueError(f"hidden layer widths must be positive, not {config.hidden}")
    if config.activation not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {ACTIVATIONS}, not {config.activation!r}")
    if not isinstance(config.schedules, Schedules):
        object.__setattr__(config, "schedules", Schedules(config.schedules))


CONFIG_CLASSES = {cls.__name__: cls for cls in (DualConfig, SimpleConfig)}


def config_to_dict(config) -> dict:
    """A config as JSON-ready data that records its class (read back by
    :func:`config_from_dict`)."""
    fields = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)}
    fields["hidden"] = list(config.hidden)
    fields["schedules"] = {k: dataclasses.asdict(v) for k, v in config.schedules.items()}
    return {"class": type(config).__name__, **fields}


def config_key(config) -> str:
    """A config as one string (JSON, keys sorted): equal configs, equal keys. Fits of equal
    configs and input widths share a compiled training graph (:func:`toolsub.models.training.
    train`'s ``key``)."""
    import json

    return json.dumps(config_to_dict(config), sort_keys=True)


def config_from_dict(data: dict):
    data = dict(data)
    name = data.pop("class", None)
    if name not in CONFIG_CLASSES:
        raise ValueError(f"unknown config class {name!r}")
    data["schedules"] = Schedules({k: Schedule(**v) for k, v in data["schedules"].items()})
    return CONFIG_CLASSES[name](**data)


def _schedules(learning_rate: float, fast: Schedule, **more: Schedule) -> Schedules:
    return Schedules(paper=Schedule(epochs=4000, batch_size=100, learning_rate=learning_rate),
                     fast=fast, **more)


#: The paper's shape network: 640 ESF features -> 100-100-25 tanh, squared-difference head.
#: Besides "paper" and "fast" it offers "scaled": the paper's schedule with a ten times larger
#: learning rate for a tenth of the epochs (no validation split).
SHAPE_DUAL = DualConfig(
    hidden=(100, 100, 25), distance="squared",
    schedules=_schedules(1e-4, Schedule(epochs=300, batch_size=100, learning_rate=1e-3,
                                        validation_fraction=0.2, patience=40),
                         scaled=Schedule(epochs=400, batch_size=100, learning_rate=1e-3)),
)
#: The paper's material network: 331 derivative bands -> 426-284-128 tanh, absolute head.
MATERIAL_DUAL = DualConfig(
    hidden=(426, 284, 128), distance="absolute",
    schedules=_schedules(1e-3, Schedule(epochs=200, batch_size=100, learning_rate=1e-3,
                                        validation_fraction=0.2, patience=30)),
)
#: Simple NN baselines (single examples, sigmoid output).
SHAPE_SIMPLE = SimpleConfig(
    hidden=(100, 100, 25), activation="tanh", dropout=0.5,
    schedules=_schedules(1e-3, Schedule(epochs=300, batch_size=32, learning_rate=1e-3,
                                        validation_fraction=0.2, patience=40)),
)
MATERIAL_SIMPLE = SimpleConfig(
    hidden=(64, 64, 32, 32), activation="leaky_relu", dropout=0.5,
    schedules=_schedules(1e-3, Schedule(epochs=300, batch_size=32, learning_rate=1e-3,
                                        validation_fraction=0.2, patience=40)),
)
#: Multi-class material classifier after Erickson et al. (2019): softmax over five materials.
MATERIAL_MULTICLASS = SimpleConfig(
    hidden=(64, 64, 32, 32), activation="leaky_relu", dropout=0.25, classes=5,
    schedules=_schedules(5e-4, Schedule(epochs=300, batch_size=32, learning_rate=5e-4,
                                        validation_fraction=0.2, patience=40)),
)

#: ``quick``: a few epochs, to run every code path in seconds (QUICK=1 experiments, ``toolsub
#: train --schedule quick``); its results mean nothing.
QUICK_SCHEDULE = Schedule(epochs=6, batch_size=100, learning_rate=1e-3)


def quick_config(config):
    """``config`` with the quick schedule as its only one (train it with schedule "quick")."""
    from dataclasses import replace

    return replace(config, schedules=Schedules(quick=QUICK_SCHEDULE))


DUAL_CONFIGS = {"shape": SHAPE_DUAL, "material": MATERIAL_DUAL}
SIMPLE_CONFIGS = {"shape": SHAPE_SIMPLE, "material": MATERIAL_SIMPLE}
