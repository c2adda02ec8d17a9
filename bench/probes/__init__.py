"""Single-purpose measurements behind bench/findings.md (probes/README.md lists them)."""
