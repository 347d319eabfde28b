"""The training-fidelity ablation study (``make ablation``): see
:mod:`toolsub.studies.ablation.run`."""
