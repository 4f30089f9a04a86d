"""The spatial families of the random designs (issue 24, scripts/spatial_designs.py) and their
campaign jobs: valid 6-6 models whose nominal pose satisfies every constraint, the planes
through it, the trace commands, and one design traced and judged by the reference."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))

import campaign  # noqa: E402
import random_designs as rd  # noqa: E402
import spatial_designs as sd  # noqa: E402

from casws.model import model_from_dict  # noqa: E402
from spatial_reference import reference_margins  # noqa: E402


@pytest.mark.parametrize("family", sd.SPATIAL_FAMILIES)
def test_spatial_draws_hold_their_nominal_pose(family):
    """Four draws per family: a spatial model of six legs (with 12 cones, or a diameter below the
    legs' least distance, by family) whose nominal pose has every reference margin >= 0; the
    same seed, index and attempt draw the same design."""
    for i in range(4):
        data, info = rd.draw(11, i, family)
        assert rd.draw(11, i, family)[0] == data
        model = model_from_dict(yaml.safe_load(rd.to_yaml(data)), source=data["name"])
        assert len(model.legs) == 6 and not model.orientation
        assert len(model.cones) == (12 if family == "spatial-cones" else 0)
        assert (model.leg_diameter is not None) == (family == "spatial-interference")
        margins = reference_margins(model, np.array([info["nominal_pose"]]))
        assert min(float(m[0]) for m in margins) >= 0.0
        (sl, orient) = info["planes"]
        assert sl["z"] == info["nominal_pose"][2] and orient["position"] == info["nominal_pose"][:3]


def test_spatial_jobs_and_commands():
    """A spatial design's jobs: its slice and its orientation workspace, with --z and
    --orientation, --position and --yaw (exact reprs), and no --workspace."""
    entry = {"name": "d", "family": "spatial", "file": "d.yaml", "classes": None,
             "planes": [{"z": 800.0, "orientation": [0.1, -0.2, 0.3], "area_fraction": 0.5},
                        {"position": [1.0, 2.0, 800.0], "yaw": 0.3, "area_fraction": 0.1}]}
    jobs = campaign.jobs({"designs": [entry]}, Path("."), maximal=True, classes=True)
    assert [j["workspace"] for j in jobs] == ["slice", "orientation"]
    assert [campaign.job_name(j) for j in jobs] == ["d.slice", "d.orientation"]
    cmd = campaign.trace_command(jobs[0], "chord", "lfopc", "o.json", "o.png")
    assert "--z=800.0" in cmd and cmd[cmd.index("--orientation") + 1:][:3] == ["0.1", "-0.2", "0.3"]
    assert "--workspace" not in cmd
    cmd = campaign.trace_command(jobs[1], "ray", "ipopt", "o.json", "o.png")
    assert cmd[cmd.index("--position") + 1:][:3] == ["1.0", "2.0", "800.0"] and "--yaw=0.3" in cmd
    assert campaign.class_label(jobs[1]) == "orientations at (1, 2, 800), yaw = 17.19 deg"


def test_one_design_traced_and_judged():
    """A kept draw of the plain family: its slice traced in this process, judged by the
    reference with no failed check; a copy of the result with one point moved 1e-3 D outward
    fails the points check."""
    import casws
    text, model, info = rd.keep_design(24, 0, "spatial")
    ws = casws.trace_workspace(model, z=info["planes"][0]["z"], orientation=tuple(info["planes"][0]["orientation"]))
    cmp = sd.judge_plane(model, ws, info["planes"][0], n=120)
    assert cmp["failed"] == [] and ws.complete
    p = ws.loops[0].points[len(ws.loops[0].points) // 3]
    c = ws.loops[0].xy.mean(axis=0)
    d = np.array([p.x, p.y]) - c
    p.x, p.y = (c + d * (1 + 1e-3 * cmp["diameter"] / math.hypot(*d)))
    assert any(f.startswith("points:") for f in sd.judge_plane(model, ws, info["planes"][0], n=120)["failed"])
