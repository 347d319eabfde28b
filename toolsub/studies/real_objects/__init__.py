"""The real-object study (``make real-objects``): see :mod:`toolsub.studies.real_objects.run`."""
