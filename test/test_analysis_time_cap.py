"""analysis.time_cap: the stage durations of a ladder and the time cap's part in them."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from traj_gen.analysis.time_cap import time_cap_use


def _traj(durations: list[float], names: list[str], nodes: int = 4) -> SimpleNamespace:
    steps = np.tile(np.asarray(durations) / nodes, (nodes, 1))
    return SimpleNamespace(extras={"stage_history__step": steps},
                           stages=[SimpleNamespace(objective_name=n) for n in names])


LADDER = ["initialize", "time", "time", "torque", "torque"]


def test_a_first_torque_stage_at_twice_the_minimum_time_is_at_its_cap():
    use = time_cap_use(_traj([0.8, 0.22, 0.25, 0.4995, 0.6], LADDER))
    assert use is not None
    assert use.min_time == pytest.approx(0.25) and use.first_torque == pytest.approx(0.4995)
    assert use.first_torque_at_cap
    assert use.final == pytest.approx(0.6) and use.stretch == pytest.approx(2.4)


def test_a_first_torque_stage_short_of_its_cap_is_not():
    use = time_cap_use(_traj([0.8, 0.22, 0.25, 0.45, 0.46], LADDER))
    assert use is not None and not use.first_torque_at_cap


def test_no_history_or_no_minimum_time_stage_gives_none():
    assert time_cap_use(SimpleNamespace(extras={}, stages=[])) is None
    assert time_cap_use(_traj([0.5], ["torque"])) is None  # a neighbour start
