"""toolsub: pick a substitute tool by reasoning about shape and material.

A reproduction of Shrivatsav, Nair and Chernova, *Tool Substitution with Shape and Material
Reasoning Using Dual Neural Networks*. Importing the package is cheap: TensorFlow, h5py and
matplotlib are imported only by the functions that need them.

Start with :mod:`toolsub.datasets` (the paper's data by name), :mod:`toolsub.actions` (actions
and suitable materials) and the readers in :mod:`toolsub.io`.
"""

__version__ = "0.1.0"
