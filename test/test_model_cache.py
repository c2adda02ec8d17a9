"""Derivation cache: timing targets, keying on the dynamics, atomic files, a user robot."""

import time
from pathlib import Path

import numpy as np
import pytest

from traj_gen.model import cache, load_robot
from traj_gen.model.derivation import dynamics_signature
from traj_gen.model.description import load_description

REPO = Path(__file__).resolve().parents[1]


def test_biped_from_scratch_then_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("TRAJ_GEN_CACHE", str(tmp_path))
    # CPU seconds of this process, the derivation's own work: the tests run two at a time
    # (pytest-xdist), and the other one's solves must not count against the target.
    t0 = time.process_time()
    fresh = load_robot("biped")
    t_scratch = time.process_time() - t0
    assert not fresh.stats["from_cache"]
    assert t_scratch < 60.0
    files = list(tmp_path.iterdir())
    assert [f.suffix for f in files] == [".pkl"]  # one entry, no temp file left behind

    t0 = time.perf_counter()
    cached = load_robot("biped")
    t_cached = time.perf_counter() - t0
    assert cached.stats["from_cache"]
    assert t_cached < 1.0
    q = fresh.q_rest + 0.1
    np.testing.assert_array_equal(cached.mass_matrix(q), fresh.mass_matrix(q))
    # the lazily unpickled symbolic model is the same model
    assert cached.symbolic.eom.shape == (10, 1)
    print(f"\nbiped: from scratch {t_scratch:.2f} CPU s, cached {t_cached * 1000:.1f} ms, "
          f"eom count_ops {cached.stats['eom_count_ops']}")


def test_key_follows_content_not_name(tmp_path, monkeypatch):
    monkeypatch.setenv("TRAJ_GEN_CACHE", str(tmp_path))
    text = (REPO / "config/robots/monopod.yaml").read_text()
    assert cache.cache_path("monopod", text) == cache.cache_path("monopod", text)
    assert cache.cache_path("monopod", text) != cache.cache_path("monopod", text + "\n# edit")
    assert cache.cache_path("monopod", text).parent == tmp_path


def test_corrupt_entry_is_rederived(tmp_path, monkeypatch):
    monkeypatch.setenv("TRAJ_GEN_CACHE", str(tmp_path))
    signature = dynamics_signature(load_description(REPO / "config/robots/monopod.yaml"))
    path = cache.cache_path("monopod", signature)  # the very entry load_robot reads
    path.write_bytes(b"not a pickle")
    rob = load_robot("monopod")
    assert not rob.stats["from_cache"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # rewritten in place
    assert load_robot("monopod").stats["from_cache"]


def test_user_robot_of_the_same_family(tmp_path, monkeypatch):
    """A user file (by path): heavier body, one-link leg. Masses, rest pose, energy hold."""
    monkeypatch.setenv("TRAJ_GEN_CACHE", str(tmp_path / "cache"))
    text = (REPO / "config/robots/monopod.yaml").read_text()
    start = text.index("      - name: shank")
    end = text.index("motor:")
    text = text[:start] + "\n" + text[end:]
    text = text.replace("name: monopod", "name: pogo").replace("mass: 1.0", "mass: 2.0")
    text = text.replace("  theta_knee_deg: [0.0, 180.0]\n", "")
    text = text.replace(", theta_knee: 90.0", "").replace("z: 0.4", "z: 0.2")
    path = tmp_path / "pogo.yaml"
    path.write_text(text)
    rob = load_robot(path)
    assert rob.coordinates[-1] == "theta_hip" and rob.joints == ("hip",)
    assert rob.total_mass == pytest.approx(2.75)
    np.testing.assert_allclose(rob.foot_positions(rob.q_rest)[0], [0, 0, 0], atol=1e-12)
    q = rob.q_rest + 0.2
    dq = np.arange(rob.nq) * 0.3 - 1.0
    assert rob.kinetic_energy(q, dq) > 0
    assert np.linalg.eigvalsh(rob.mass_matrix(q)).min() > 0
