"""The environment refuses bad settings by name, at make and at reset, with the library's error
type — and a refused reset leaves the environment usable."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from rfp_sim.env import DisturbanceEnv
from rfp_sim.errors import RfpSimError

PLAN = Path(__file__).parent / "data" / "sim_reference_ge.npz"  # a g_E plan on the LWR4+, 1 s


@pytest.fixture(scope="module")
def env():
    made = DisturbanceEnv(trajectory=str(PLAN))
    yield made
    made.close()


@pytest.mark.parametrize(("settings", "words"), [
    ({"payload_kg": "heavy"}, "payload_kg must be a number, got 'heavy'"),
    ({"payload_kg": -1.0}, "payload_kg must be a mass >= 0"),
    ({"bandwidth_rad_s": None}, "bandwidth_rad_s must be a number"),
    ({"damping": True}, "damping must be a number"),
    ({"integral": "no"}, "integral must be True or False"),
    ({"use_cache": 1}, "use_cache must be True or False"),
    ({"action_mode": "speed"}, "unknown action_mode 'speed'"),
    ({"f_max_n": 1e9}, "f_max_n must be a positive finite number <= 1e+06"),
    ({"objective": 3}, "objective must be"),
    ({"robot": 7}, "robot must be"),
    ({"disturbance": 5}, "disturbance must be a name"),
    ({"disturbance": "impulse", "disturbance_params": [350.0]}, "disturbance_params must be"),
    ({"disturbance": "impulse", "disturbance_params": {"peak": 1e9}}, "peak must be"),
    ({"disturbance": "random", "disturbance_params": {"pushes": 2.5}},
     "pushes must be an integer"),
    ({"disturbance": "impulse", "disturbance_params": {"center": 5.0}},
     "center 5.0 s is outside the 1 s run"),
])
def test_bad_settings_are_refused_at_make_and_at_reset(env, settings, words):
    with pytest.raises(RfpSimError, match=re.escape(words)):
        DisturbanceEnv(trajectory=str(PLAN), **settings)
    with pytest.raises(RfpSimError, match=re.escape(words)):
        env.reset(seed=0, options=settings)
    env.reset(seed=0)  # still usable
    assert env.settings.disturbance is None


def _joint_range(env: DisturbanceEnv) -> np.ndarray:
    """(n, 2) [rad] joint ranges as MuJoCo's model reads them from the MJCF."""
    model = env.parts.loop.model
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
           for name in env.parts.robot.mj_joint_names]
    return model.jnt_range[ids]


@pytest.mark.parametrize("case", ["nan", "inf-speed", "short", "long", "text", "nested",
                                  "outside-range"])
def test_bad_initial_states_are_refused_by_name(env, case):
    n = env.parts.robot.nq
    start = env.parts.trajectory.q[0]
    if case == "outside-range":
        q0 = start.copy()
        q0[3] = _joint_range(env)[3, 1] + 0.1  # [rad] past the upper limit of joint 4
        options, words = {"q0": q0}, r"q0 of joint 4 \(\w+\) is .* outside its range"
    else:
        options, words = {
            "nan": ({"q0": np.full(n, np.nan)}, r"q0 must be 7 finite joint angles.*q0\[0\]"),
            "inf-speed": ({"v0": [0.0] * (n - 1) + [np.inf]}, r"v0 must be 7 finite .*v0\[6\]"),
            "short": ({"q0": start[:3]}, r"q0 must be 7 .*shape \(3,\)"),
            "long": ({"v0": np.zeros(n + 1)}, r"v0 must be 7 .*shape \(8,\)"),
            "text": ({"q0": "home"}, "q0 must be 7 finite joint angles"),
            "nested": ({"q0": [start]}, r"shape \(1, 7\)"),
        }[case]
    with pytest.raises(RfpSimError, match=words):
        env.reset(seed=0, options=options)
    obs, _ = env.reset(seed=0, options={"q0": start})  # a good one still resets
    np.testing.assert_array_equal(obs["q"], start.astype(np.float32))
