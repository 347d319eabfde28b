"""Household objects made in code from the physics of the six actions (issue 38's study, in
progress): :mod:`~toolsub.studies.household.families` declares the families and their ranges
in metres, :mod:`~toolsub.studies.household.generate` makes seeded meshes of them,
:mod:`~toolsub.studies.household.labels` says what each is good for,
:mod:`~toolsub.studies.household.rig` sees it as the data set's camera does, and
:mod:`~toolsub.studies.household.run` trains shape learners on those views.

Only the study's name constants live here (every module of the study imports its package)."""

#: The study's folder under the results folder (its command: ``household``).
FOLDER = "household"
#: The make target that runs it.
TARGET = "make household"
