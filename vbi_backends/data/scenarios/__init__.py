"""Example scenario files for ``vbi run --example NAME`` (see vbi_backends.scenario_io)."""
