"""Composition time of a model with many static bodies, with and without naming them first.

A two-link arm beside N static boxes (each body with an ``<inertial>`` and an unnamed geom).
dm_control names an unnamed element while writing the XML by scanning all elements of its kind,
so composing is quadratic in N; :func:`rfp_sim.model.compose.compose` names them in one pass first.
Both are timed side by side in one run (``--sizes``); ``ratio`` is unnamed / named.

    python benchmarks/model_loading.py --json --sizes 250 500 1000
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path
from unittest import mock

from rfp_sim.model import compose as models


def scene(n_static: int) -> str:
    """MJCF text: N static boxes and a one-joint arm with an ``ee`` site."""
    boxes = "".join(
        f'<body name="s{i}" pos="{0.01 * i:g} 1 0"><inertial pos="0 0 0" mass="1" '
        'diaginertia="0.01 0.01 0.01"/><geom type="box" size="0.01 0.01 0.01"/></body>'
        for i in range(n_static))
    return f"""<mujoco model="scene"><worldbody>{boxes}
<body name="base"><inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="l1" pos="0 0 0.1"><joint name="s" axis="0 1 0"/>
<inertial pos="0.15 0 0" mass="1" diaginertia="0.001 0.008 0.008"/>
<geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/><site name="ee" pos="0.3 0 0"/>
</body></body></worldbody><actuator><motor joint="s" ctrlrange="-10 10"/></actuator></mujoco>"""


def _time_compose(path: Path) -> float:
    start = time.perf_counter()
    models.compose(path)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000])
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            path = Path(tmp) / f"scene{n}.xml"
            path.write_text(scene(n))
            named = _time_compose(path)
            with mock.patch.object(models, "_name_unnamed", lambda root: None):
                unnamed = _time_compose(path)
            rows.append({"static_bodies": n, "compose_s": named,
                         "compose_unnamed_s": unnamed, "ratio": unnamed / named})
    result = {"machine": platform.processor() or platform.machine(), "rows": rows}
    if args.json:
        print(json.dumps(result))
        return
    for r in rows:
        print(f"{r['static_bodies']:6d} static bodies: compose {r['compose_s']:.2f} s, "
              f"without naming first {r['compose_unnamed_s']:.2f} s ({r['ratio']:.1f}x)")


if __name__ == "__main__":
    main()
