"""toolsub: pick a substitute tool by reasoning about shape and material.

A reproduction of Shrivatsav, Nair and Chernova, *Tool Substitution with Shape and Material
Reasoning Using Dual Neural Networks*. Importing the package is cheap: TensorFlow, h5py and
matplotlib are imported only by the functions that need them.

Start with :mod:`toolsub.datasets` (the paper's data by name), :mod:`toolsub.actions` (actions
and suitable materials) and the readers in :mod:`toolsub.io`.
"""

__version__ = "0.1.0"

import os as _os
import tempfile as _tempfile


def _keep_out_of_home() -> None:
    # Keras writes ~/.keras/keras.json when imported and matplotlib its font cache under
    # ~/.cache and ~/.config: a user's home is not toolsub's to write. Their caches go to a
    # folder of this user's under the temporary directory instead (a setting of the user's
    # own wins).
    user = getattr(_os, "getuid", lambda: "user")()
    try:
        temporary = _tempfile.gettempdir()
    except OSError:     # none takes a file (a full disk): the command says so when it writes
        temporary = _os.environ.get("TMPDIR") or "/tmp"
    folder = _os.path.join(temporary, f"toolsub-{user}")
    _os.environ.setdefault("KERAS_HOME", _os.path.join(folder, "keras"))
    _os.environ.setdefault("MPLCONFIGDIR", _os.path.join(folder, "matplotlib"))


_keep_out_of_home()
