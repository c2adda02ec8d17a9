"""`traj-gen plan` end to end for a tiny N."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.cli import main
from traj_gen.trajectory import Trajectory


def test_cli_plan_writes_a_loadable_trajectory_and_serves_it_again(tmp_path, capsys):
    import numpy as np

    out, again = tmp_path / "hop.npz", tmp_path / "again.npz"
    argv = ["plan", "monopod-hop", "--friction", "cone", "--mu", "0.2", "--seed", "0",
            "--seed", "1", "--nodes", "12", "--final-eps", "1e-2", "--backend", "casadi",
            "--library", str(tmp_path / "library")]
    code = main([*argv, "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "stage 0" in text and "problem size" in text and "PASSED" in text
    traj = Trajectory.load(out)
    assert traj.n_nodes == 12 and traj.success
    assert traj.stages[-1].eps == 1e-2
    assert traj.request["friction"] == "cone"
    (recorded,) = (tmp_path / "library").glob("monopod-hop_*.mcap")
    assert f"recorded at {recorded}" in text
    # The same request again: served from the library file, no stage solved.
    assert main([*argv, "--out", str(again)]) == 0
    text = capsys.readouterr().out
    assert "served from the library" in text and "stage 0" not in text
    np.testing.assert_array_equal(Trajectory.load(again).q, traj.q)


def test_cli_rejects_a_bad_field(capsys):
    assert main(["plan", "monopod-hop", "--mu", "-3"]) == 2
    assert "mu" in capsys.readouterr().err


def test_cli_turn_angle_reaches_the_request_and_is_range_checked(capsys):
    from traj_gen.cli import build_parser, build_request

    args = build_parser().parse_args(["plan", "turn", "--target-speed", "2",
                                      "--turn-angle", "-67.5", "--set", "final_velocity=heading"])
    request = build_request(args)
    assert (request.task, request.robot) == ("turn", "biped")  # the task's robot by default
    assert (request.turn_angle, request.target_speed) == (-67.5, 2.0)
    assert request.extras["final_velocity"] == "heading"
    assert main(["plan", "turn", "--turn-angle", "500", "--set",
                 "apex_from=/nonexistent.npz"]) == 2
    assert "turn_angle" in capsys.readouterr().err
