"""Every limit toolsub puts on its inputs, in one place, and the one check of seeds and draws.

docs/bad-input.md states these numbers (a test checks that it does); each
reader names the limit in its error when a file passes it. The limits are chosen so that a
file that passes them is read in bounded time and memory (under 1 GB for any input under
100 MB), and so that no released or realistically written file comes near them.
"""

from __future__ import annotations

import numbers

KiB, MiB = 1 << 10, 1 << 20

# --- PLY clouds ------------------------------------------------------------------------------
#: The header (everything up to ``end_header``) may be at most this long; only this much is
#: read before a file is known to be a PLY.
PLY_MAX_HEADER_BYTES = 16 * MiB
#: Elements a header may declare (vertex, face, camera, ...).
PLY_MAX_ELEMENTS = 100_000
#: Properties one element may declare.
PLY_MAX_PROPERTIES = 100_000
#: Vertices a cloud may have (ten times the largest released cloud would be 10 million;
#: downsample a larger scan first). 20 million float32 points take 240 MB.
PLY_MAX_VERTICES = 20_000_000
#: Records of varying length (faces mixing triangles and quads, say) one element may have:
#: they are walked one by one (about 80 ns each). Elements of constant-length records are
#: checked at once, whatever their count.
PLY_MAX_WALKED_RECORDS = 20_000_000
#: One line of an ASCII body (one record) may be at most this long.
PLY_MAX_ASCII_LINE_BYTES = 4 * MiB

# --- text tables (SCiO exports, ESF tables) ----------------------------------------------------
#: A CSV table may be at most this large (the largest released table is about 4 MB).
TEXT_MAX_BYTES = 512 * MiB
#: One CSV cell may hold at most this many characters (the csv module's own limit).
CSV_MAX_CELL_CHARS = 131_072
#: Columns one CSV row may have.
CSV_MAX_COLUMNS = 100_000
#: One line of a data set's own table (a row: a spectrum of 100,000 bands fits) may be at
#: most this long.
TABLE_MAX_LINE_BYTES = 16 * MiB

#: A value of a data set's own spectrum (``spectra.csv``) may be at most this large in size:
#: far above any reflectance or count, far below what overflows the networks' arithmetic.
SPECTRUM_MAX_ABS = 1e9

# --- .npz files (scorers, model sets) ----------------------------------------------------------
#: One member of a .npz may inflate to at most this many bytes ...
NPZ_MAX_MEMBER_BYTES = 256 * MiB
#: ... and all its members together to at most this many.
NPZ_MAX_TOTAL_BYTES = 256 * MiB
#: Members one .npz may have.
NPZ_MAX_MEMBERS = 1_000

# --- JSON (model-set manifests, model metadata) ------------------------------------------------
#: A JSON document (a manifest, a model's metadata) may be at most this large ...
JSON_MAX_BYTES = 4 * MiB
#: ... and nest arrays and objects at most this deep.
JSON_MAX_DEPTH = 64

# --- seeds ------------------------------------------------------------------------------------
#: The largest random seed (``--seed``, a step's ``seed``): the ESF's generator takes 32 bits.
MAX_SEED = 2 ** 32 - 1

# --- what a model set may ask for --------------------------------------------------------------
#: ESF draws a shape model may average per cloud (``--esf-draws``, a manifest's ``draws``).
MAX_ESF_DRAWS = 64
#: Models (action x modality) one model set may hold.
MAX_MODELS = 1_000
#: Characters of a name of a data set's (an action's becomes part of a file name; the rule of
#: names is :mod:`toolsub.io.names`).
MAX_NAME_CHARS = 64


def check_seed(value, what: str = "seed") -> int:
    """``value`` as an int if it is a whole number from 0 to :data:`MAX_SEED`, else a
    ValueError naming ``what``.

    >>> check_seed(7)
    7
    >>> check_seed(-1, "--seed")
    Traceback (most recent call last):
    ValueError: --seed must be in [0, 2**32 - 1], not -1
    """
    value = _whole_number(value, what)
    if not 0 <= value <= MAX_SEED:
        raise ValueError(f"{what} must be in [0, 2**32 - 1], not {value}")
    return value


def check_draws(value, what: str = "draws") -> int:
    """``value`` as an int if it is a whole number of ESF draws from 1 to
    :data:`MAX_ESF_DRAWS`, else a ValueError naming ``what``.

    >>> check_draws(8)
    8
    >>> check_draws(65)
    Traceback (most recent call last):
    ValueError: draws must be from 1 to 64, not 65
    """
    value = _whole_number(value, what)
    if not 1 <= value <= MAX_ESF_DRAWS:
        raise ValueError(f"{what} must be from 1 to {MAX_ESF_DRAWS}, not {value}")
    return value


def _whole_number(value, what: str) -> int:
    # bool is an int to Python, and a float or a string of digits is a slip: all refused.
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{what} must be a whole number, not {value!r}")
    return int(value)
