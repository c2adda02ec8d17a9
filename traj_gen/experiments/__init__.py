"""Experiments: presets, the seeds of one experiment, their folders and resume, the Dask grid
and SLURM, reports and stitched long horizons. Every seed goes through ``planning.serve``."""
