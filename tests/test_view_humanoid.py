"""The viewer's humanoid: TALOS's meshes played through the whole-body IK of the walk.

Needs the ``[sim]`` and ``[view]`` extras in one environment (``.ci/sim.sh`` installs both);
the server is driven through its Python API (no browser needed: the nodes are checked
where the server keeps them).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from support.browser import free_port
from support.sim import require_sim

require_sim("pink", "viser", "trimesh")

import pinocchio as pin  # noqa: E402

from pivotgait.view.app import Viewer  # noqa: E402
from pivotgait.view.humanoid import humanoid_available  # noqa: E402

pytestmark = pytest.mark.sim

WAIT_S = 120.0


@pytest.fixture(scope="module")
def viewer():
    v = Viewer(None, robot="talos", port=free_port(), goal=(0.3, 0.8, math.pi / 2))
    v.wait_drawn(1, timeout_s=WAIT_S)
    v.wait_walk(timeout_s=WAIT_S)
    yield v
    v.stop()


def _sole_world(hum, q, frame: int) -> np.ndarray:
    pin.framesForwardKinematics(hum.model, hum.data, q)
    return np.array(hum.data.oMf[frame].translation)


def test_the_extra_is_found_and_offered(viewer):
    assert humanoid_available()
    assert viewer.panel.humanoid.value is True and viewer.panel.humanoid.disabled is False


def test_the_robot_walks_the_pattern(viewer):
    """Every sample has a configuration; at each time the slider picks, the drawn meshes sit
    where forward kinematics of that sample puts them, and the robot's soles are on the
    pattern's feet."""
    pattern = viewer.player.pattern
    drawing = viewer.player.humanoid
    assert pattern is not None and drawing is not None and drawing.q is not None
    assert drawing.q.shape == (pattern.n, drawing.meshes.hum.model.nq)
    assert len(drawing._nodes) >= 40  # TALOS's visual meshes
    hum = drawing.meshes.hum
    positions = []
    for t_s in (0.0, 0.4 * pattern.duration_s, pattern.duration_s):
        viewer.panel.time.value = round(t_s, 2)  # as the slider in the page does
        k = int(np.clip(np.searchsorted(pattern.t, float(viewer.panel.time.value)), 0, pattern.n - 1))
        q = drawing.q[k]
        poses = drawing.meshes.poses(q)
        for i, node in drawing._nodes.items():
            assert node.visible
            np.testing.assert_allclose(node.position, poses[i][0], atol=1e-6)
            wxyz = np.asarray(node.wxyz)
            assert abs(abs(float(np.dot(wxyz, poses[i][1]))) - 1.0) < 1e-6
        for frame, foot in ((hum.left_sole, pattern.left[k]), (hum.right_sole, pattern.right[k])):
            assert np.linalg.norm(_sole_world(hum, q, frame) - foot[:3]) < 0.01
        positions.append(np.array(next(iter(drawing._nodes.values())).position))
    assert np.linalg.norm(positions[-1] - positions[0]) > 0.3  # the robot has walked


def test_unticking_hides_the_robot_and_ticking_brings_it_back(viewer):
    drawing = viewer.player.humanoid
    viewer.panel.humanoid.value = False
    assert drawing.q is None and not any(n.visible for n in drawing._nodes.values())
    viewer.panel.humanoid.value = True
    viewer.wait_walk(timeout_s=WAIT_S)
    assert drawing.q is not None and drawing.q.shape[0] == viewer.player.pattern.n
    viewer.panel.time.value = 1.0
    assert all(n.visible for n in drawing._nodes.values())


def test_a_new_plan_gets_its_own_robot_walk(viewer):
    old = viewer.player.humanoid.q
    seq = viewer.set_goal(-0.3, 1.2, math.pi / 2)
    assert seq is not None and viewer.wait_drawn(seq, timeout_s=WAIT_S).error is None
    viewer.wait_walk(timeout_s=WAIT_S)
    q = viewer.player.humanoid.q
    assert q is not None and q.shape[0] == viewer.player.pattern.n
    assert q.shape != old.shape or not np.allclose(q, old)
    assert "humanoid: TALOS" in viewer.panel.humanoid_info.content
