"""Analysis of trajectories: metrics on plain arrays, thin Trajectory wrappers, plots, GIFs.

Pure Python (numpy, matplotlib); no ROS. Definitions, thresholds and units: docs/analysis.md.

Layout:
    intervals   time sets (sorted disjoint intervals): measure, union, intersection
    contact     contact / flight / slip phases and shares, effective friction ratio
    gait        Froude number, walk/run, periodicity of steady-state gaits
    turning     system and path heading, overshoot and initial undershoot
    speed       acceleration rates, sliding-mass (bang-coast-bang) fit
    kinematics  Trajectory + robot model -> foot heights and speeds, skeleton for drawing
    plots       PNG writers;  animation: GIF writer;  summary: summarize()

plots and animation import matplotlib; import them explicitly (they are not loaded here).
"""

from traj_gen.analysis.summary import summarize

__all__ = ["summarize"]
