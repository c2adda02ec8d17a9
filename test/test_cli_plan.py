"""`traj-gen plan` end to end for a tiny N."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.cli import main
from traj_gen.trajectory import Trajectory


def test_cli_plan_writes_a_loadable_trajectory(tmp_path, capsys):
    out = tmp_path / "hop.npz"
    code = main(["plan", "monopod-hop", "--friction", "cone", "--mu", "0.2", "--seed", "0",
                 "--seed", "1", "--nodes", "12", "--final-eps", "1e-2", "--backend", "casadi",
                 "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "stage 0" in text and "problem size" in text and "PASSED" in text
    traj = Trajectory.load(out)
    assert traj.n_nodes == 12 and traj.success
    assert traj.stages[-1].eps == 1e-2
    assert traj.request["friction"] == "cone"


def test_cli_rejects_a_bad_field(capsys):
    assert main(["plan", "monopod-hop", "--mu", "-3"]) == 2
    assert "mu" in capsys.readouterr().err


def test_cli_turn_angle_reaches_the_request_and_is_range_checked(capsys):
    import argparse

    from traj_gen.cli import build_parser, build_request

    args = build_parser().parse_args(["plan", "turn", "--target-speed", "2",
                                      "--turn-angle", "-67.5"])
    assert isinstance(args, argparse.Namespace)
    assert build_request(args).turn_angle == -67.5
    assert main(["plan", "turn", "--turn-angle", "500", "--set",
                 "apex_from=/nonexistent.npz"]) == 2
    assert "turn_angle" in capsys.readouterr().err
