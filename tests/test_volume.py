"""The volume of a constant-orientation workspace by adaptive slices (casws.volume), against a
closed form, and its mesh, document, command line and errors.

The shell: three legs from one base joint to one platform joint, all at the origin, l1 in
[1, 2] and the others in [0.5, 3] (never active where l1 holds), so the workspace is the
spherical shell 1 <= |P| <= 2 whatever R.  Above z = 0 its slices are annuli, of area 3 pi
below z = 1 and pi (4 - z^2) above (the void closes at z = 1, where A' jumps from 0 to -2 pi),
and its volume is 2/3 pi (2^3 - 1^3) = 14 pi / 3.  The hexapod's volume against the reference
grid's is scripts/bench_volume.py (scripts/BENCHMARKS.md).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import casws
from casws.model import load_model

SHELL = """\
name: shell
description: a spherical shell 1 <= |P| <= 2, for casws.volume's tests
base: {B: [0, 0, 0]}
platform: {P: [0, 0, 0]}
legs:
  - {name: l1, base: B, platform: P, min: 1, max: 2}
  - {name: l2, base: B, platform: P, min: 0.5, max: 3}
  - {name: l3, base: B, platform: P, min: 0.5, max: 3}
"""
EXACT = 14.0 * math.pi / 3.0
#: Above z = 0.1 (the clip): 3 pi 0.9 + pi int_1^2 (4 - z^2) dz.
EXACT_CLIPPED = math.pi * (3 * 0.9 + 5.0 / 3.0)


@pytest.fixture(scope="module")
def shell_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("shell") / "shell.yaml"
    path.write_text(SHELL)
    return path


@pytest.fixture(scope="module")
def shell_volume(shell_file):
    return casws.volume(load_model(shell_file), z_range=(0.1, 5.0), tolerance=2e-3, workers=1)


def test_the_heights_of_the_shell(shell_file):
    """The legs reach z in [-2, 2]; clipped to [0, 5], the one interval [0, 2], ending where the
    workspace does (to 1e-6) and at the clip."""
    from casws.volume import z_extent
    full, intervals = z_extent(load_model(shell_file), (0.0, 0.0, 0.0), (0.0, 5.0))
    assert full == (0.0, 2.0)
    (a, b, end_a, end_b), = intervals
    assert a == 0.0 and not end_a and b == pytest.approx(2.0, abs=1e-6) and end_b


def test_the_shell_volume_against_the_closed_form(shell_volume):
    """Clipped to z >= 0.1, tolerance 2e-3: complete, within 2e-3 of 3 pi 0.9 + 5 pi / 3 and within
    its own estimate plus the slices' chords (1e-3); every traced slice's area within 0.5% of
    3 pi or pi (4 - z^2).  The slices gather where the area is not smooth: the first panel
    [0.1, 0.575], where A is constant (its estimate 0), keeps its three slices, while the
    panels about the kink z = 1 are split to 0.12 or less."""
    v = shell_volume
    assert v.complete, v.missing
    assert abs(v.volume - EXACT_CLIPPED) <= 2e-3 * EXACT_CLIPPED
    assert abs(v.volume - EXACT_CLIPPED) <= v.error + 1e-3 * EXACT_CLIPPED
    traced = [s for s in v.slices if s["traced"]]
    for s in traced:
        z = s["z"]
        assert s["area"] == pytest.approx(3 * math.pi if z < 1 else math.pi * (4 - z * z), rel=5e-3, abs=1e-3)
        if abs(z - 1.0) > 0.01:
            assert (s["components"], s["voids"]) == ((1, 1) if z < 1 else (1, 0))
    zs = np.array([s["z"] for s in v.slices])
    assert np.sum((zs > 0.11) & (zs < 0.57)) == 1
    near = np.sort(zs[np.abs(zs - 1.0) <= 0.25])
    assert len(near) >= 4 and np.max(np.diff(near)) <= 0.12
    assert v.slices[-1] == {**v.slices[-1], "traced": False, "area": 0.0, "complete": True}
    assert v.slices[0]["z"] == 0.1 and v.slices[0]["traced"]


def test_the_mesh_is_closed_and_holds_the_volume(shell_volume, tmp_path):
    """The STL read back by trimesh: watertight, consistently wound, its volume within 2% of the
    clipped shell's (a flat cap at z = 0.1); the PLY and OBJ the same mesh."""
    trimesh = pytest.importorskip("trimesh")
    pytest.importorskip("skimage")
    from casws.mesh import export_mesh
    vols = []
    for ext in ("stl", "ply", "obj"):
        path = export_mesh(shell_volume, tmp_path / f"shell.{ext}")
        mesh = trimesh.load(path)
        assert mesh.is_watertight and mesh.is_winding_consistent, ext
        vols.append(mesh.volume)
    assert abs(vols[0] - EXACT_CLIPPED) <= 0.02 * EXACT_CLIPPED
    assert vols[1] == pytest.approx(vols[0], rel=1e-6) and vols[2] == pytest.approx(vols[0], rel=1e-6)


def test_the_command_line_writes_the_documents(shell_file, tmp_path, capsys):
    """Two worker processes, a loose tolerance: exit 0, volume.json (casws.volume/1, validated
    with every slice's casws.result/1 file by the suite's fixture), volume.png, progress."""
    from casws.volume import main
    out = tmp_path / "vol"
    assert main([str(shell_file), "--z-range", "0", "5", "--tolerance", "0.05", "--workers", "2", "--out",
                 str(out)]) == 0
    doc = json.loads((out / "volume.json").read_text())
    assert doc["schema"] == "casws.volume/1" and doc["complete"] and (out / "volume.png").stat().st_size > 1000
    assert doc["volume"] == pytest.approx(EXACT, rel=0.05)
    assert all((out / s["result"]).is_file() for s in doc["slices"] if s["traced"])
    captured = capsys.readouterr()
    assert "volume:" in captured.out and "[casws volume" in captured.err


@pytest.mark.parametrize("args, fragment", [
    (["models/haug_standard.yaml"], "a volume is for spatial models"),
    (["SHELL", "--tolerance", "2"], "--tolerance: must be a relative error in (0, 1)"),
    (["SHELL", "--z-range", "5", "1"], "--z-range: must be ZMIN ZMAX with ZMIN < ZMAX"),
    (["SHELL", "--orientation", "0", "a", "0"], "--orientation: must be an angle"),
    (["SHELL", "--export", "x.step"], "unknown mesh format '.step'"),
    (["SHELL", "--export", "nowhere/x.stl"], "no folder"),
    (["SHELL", "--workers", "0"], "--workers: must be a positive integer"),
])
def test_bad_input_is_one_line(args, fragment, shell_file, tmp_path, capsys):
    from pathlib import Path
    from casws.volume import main
    root = Path(__file__).resolve().parents[1]
    args = [str(shell_file) if a == "SHELL" else str(root / a) if a.endswith(".yaml") else a for a in args]
    args = [str(tmp_path / a) if a in ("x.step", "nowhere/x.stl") else a for a in args]
    assert main([*args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("casws: error: ") and "\n" not in err and fragment in err, err


def test_the_mesh_goes_into_the_output_folder(shell_file, tmp_path):
    """``--out DIR --export DIR/FILE.stl``: DIR does not exist yet; the volume makes it, then the mesh."""
    trimesh = pytest.importorskip("trimesh")
    pytest.importorskip("skimage")
    from casws.volume import main
    out = tmp_path / "new"
    assert main([str(shell_file), "--z-range", "1.5", "5", "--tolerance", "0.05", "--workers", "1", "--out",
                 str(out), "--export", str(out / "shell.stl"), "--quiet"]) == 0
    mesh = trimesh.load(out / "shell.stl")
    exact = math.pi * (4 * 0.5 - (2 ** 3 - 1.5 ** 3) / 3)
    assert mesh.is_watertight and abs(mesh.volume - exact) <= 0.02 * exact


def test_the_module_is_callable(shell_file):
    """``casws.volume(model, ...)`` whichever ``casws.volume`` is (the function, or the module
    once imported as one)."""
    import importlib
    mod = importlib.import_module("casws.volume")
    assert callable(casws.volume) and callable(mod)
    v = mod(str(shell_file), z_range=(1.5, 5.0), tolerance=0.05, workers=1)
    exact = math.pi * (4 * 0.5 - (2 ** 3 - 1.5 ** 3) / 3)            # int_1.5^2 pi (4 - z^2) dz
    assert v.complete and v.volume == pytest.approx(exact, rel=0.01)
    assert np.isclose(v.z_range[0], 1.5)
