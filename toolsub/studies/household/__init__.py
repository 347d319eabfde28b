"""Household objects made in code from the physics of the six actions (issue 38's study, in
progress): :mod:`~toolsub.studies.household.families` declares the families and their ranges
in metres, :mod:`~toolsub.studies.household.generate` makes seeded meshes of them,
:mod:`~toolsub.studies.household.labels` says what each is good for (the scoop test's flood:
:mod:`~toolsub.studies.household.containment`), :mod:`~toolsub.studies.household.rig` sees it
as the data set's camera does, :mod:`~toolsub.studies.household.run` trains shape learners on
those views (the point network: :mod:`~toolsub.studies.household.pointnet`) and measures them
on the real objects, :mod:`~toolsub.studies.household.report` and
:mod:`~toolsub.studies.household.figures` show the results.

Only the study's name constants live here (every module of the study imports its package)."""

#: The study's folder under the results folder (its command: ``household``).
FOLDER = "household"
#: The make target that runs it.
TARGET = "make household"
