"""Household objects made in code from the physics of the six actions (issue 38's study, in
progress): :mod:`toolsub.studies.household.families` declares the families and their ranges in
metres, :mod:`toolsub.studies.household.generate` makes seeded meshes of them.

Only the study's name constants live here (every module of the study imports its package)."""

#: The study's folder under the results folder.
FOLDER = "household"
