"""The one way in for a request: ``serve`` (library, prerequisites, checkpoint, the solve,
the recording) and ``plan`` (one problem, seed by seed), above tasks and the optimizer."""
