"""The training-fidelity ablation study (``make ablation``): see
:mod:`toolsub.studies.ablation.run`.

Only the study's name constants live here (every module of the study imports its package)."""

#: The study's folder under the results folder (its command: ``ablation``).
FOLDER = "ablation"
#: The make target that runs it.
TARGET = "make ablation"
