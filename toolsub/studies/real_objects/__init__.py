"""The real-object study (``make real-objects``): see :mod:`toolsub.studies.real_objects.run`.

Only the study's name constants live here: every module of the study imports its package, so
anything more would enter the code fingerprint of each of its cells."""

#: The study's folder under the results folder (its command: ``real-objects``).
FOLDER = "real_objects"
#: The make target that runs it.
TARGET = "make real-objects"
