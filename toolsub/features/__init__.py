"""Features computed from raw inputs: ESF shape descriptors from point clouds (:mod:`.esf`)."""
