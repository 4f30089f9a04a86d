"""Regenerate the thesis's workspace figures from the YAML models, one PNG per figure.

Figures 2-10 and 2-11 (two-leg manipulator, ray method), 3-3 to 3-6 (the 3 x 3
leg-limit variations of Haug's platform, radiating point marked +), 3-7
(non-convexity), 4-6 and 4-7 (two-leg, chord method), 4-9 (Merlet's M1-M4 with
the working point at the centroid, chord method, P-I points marked i), 5-2
(M3 with the working point at C, 5 <= l_i <= 20), 5-7 (M1 and M3 at C, ray
method) and 5-8 (M2 and M4 at C, chord method).  Where casws finds more than
the thesis shows (a further component, a void), the figure shows it.

Figure 5-3 (the boundary mapped by rays from u0 = (10, 25) at 5 degree
increments with the +phi and with the -phi modification (5.8), each pass drawn
on its own over the maximal workspace) is the thesis's experiment itself:
problem (i) with the modified objective, each ray started from the previous
solution (:func:`casws.problems.ray_problem`, ``phi_sign``).  A second row shows
phi against the ray direction theta (as in Figure 5-4): the two x-y paths
coincide where the farthest point of a ray does not depend on phi, and the
passes differ in the orientation they report.

Usage: ``python scripts/reproduce_thesis.py --out DIR [--solver lfopc|ipopt]``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import numpy as np  # noqa: E402

import casws  # noqa: E402
from casws.geometry import dist_to_polyline  # noqa: E402
from casws.problems import ray_problem  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"


def panel(ax, stem, method, solver, title=None):
    ws = casws.trace_workspace(str(MODELS / f"{stem}.yaml"), method=method, solver=solver)
    ws.plot(ax, labels=False)
    ax.set_title(title or f"{stem} ({method})" + ("" if ws.complete else " INCOMPLETE"), fontsize=8)
    ax.tick_params(labelsize=6)
    return ws


def grid_figure(rows, method, solver, path, suptitle, size=3.0):
    nr, nc = len(rows), max(len(r) for r in rows)
    fig, axes = plt.subplots(nr, nc, figsize=(size * nc, size * nr), squeeze=False)
    for i, row in enumerate(rows):
        for j, stem in enumerate(row):
            if stem is None:
                axes[i][j].axis("off")
                continue
            panel(axes[i][j], stem, method, solver, title=stem.replace("haug_", "") if "haug" in stem else None)
    fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")


def ray_pass(model, u0, sign, solver, step_deg=5.0):
    """Problem (i) on the rays from u0 at ``step_deg`` increments with the modification (5.8)
    ``sign * phi``, each started from the previous solution; returns the points (x, y, phi,
    active set) of the rays that converged."""
    prob = ray_problem(model)
    sol = casws.get_solver(solver)
    # the first ray starts from u0 itself, at the mid orientation (2.11)
    x = prob.encode(u0, model.w_bar if model.has_w else None)
    out = []
    for th in np.radians(np.arange(0.0, 360.0, step_deg)):
        s = np.array([np.cos(th), np.sin(th)])
        r = sol.solve(prob, x, prob.pack(u0=u0, s=s, phi_sign=sign))
        if r.success:
            out.append((prob.decode_u(r.x), float(prob.decode_w(r.x)[0]), r.active))
            x = r.x
    return out


def figure_5_3(solver, path):
    """The +phi and -phi passes of the ray method on M3 at C (5 <= l_i <= 20), u0 = (10, 25)."""
    model = casws.load_model(MODELS / "merlet_M3_C_fig5-2.yaml")
    full = casws.trace_workspace(model, method="chord", solver=solver)
    u0 = np.array([10.0, 25.0])           # the thesis's radiating point (5.3)
    at_p = {f"{leg.name}.{s}" for leg in model.legs if np.hypot(*leg.platform_xy) == 0 for s in ("min", "max")}
    fig, axes = plt.subplots(2, 2, figsize=(8, 7.5))
    passes = {}
    for j, (sign, name) in enumerate(((1.0, "(a) +phi modification"), (-1.0, "(b) -phi modification"))):
        pts = ray_pass(model, u0, sign, solver)
        passes[sign] = pts
        U = np.array([p[0] for p in pts])
        ax = axes[0][j]
        for lp in sorted(full.loops, key=lambda lp: lp.kind != "outer"):     # voids over the outer fill
            P = np.array([[q.x, q.y] for q in lp.points])
            ax.fill(P[:, 0], P[:, 1], color="0.88" if lp.kind == "outer" else "white", zorder=0)
        ax.plot(*np.vstack([U, U[:1]]).T, "-", color="C0", lw=1)
        red = np.array([len(p[2]) == 1 and p[2][0] in at_p for p in pts])
        ax.plot(U[red, 0], U[red, 1], ".", color="C3", ms=4, label="redundant (only the leg at P active)")
        ax.plot(U[~red, 0], U[~red, 1], ".", color="C0", ms=4, label="not redundant")
        ax.plot(*u0, "k+", ms=9)
        ax.set_aspect("equal")
        ax.set_title(f"{name}, {len(pts)} rays", fontsize=8)
        ax.tick_params(labelsize=6)
        th = np.degrees(np.arctan2(U[:, 1] - u0[1], U[:, 0] - u0[0]))
        ph = np.array([p[1] for p in pts])
        o = np.argsort(th)
        axes[1][j].plot(th[o], ph[o], ".-", color="C0", ms=3, lw=0.8)
        axes[1][j].set_xlabel("ray direction theta [deg]", fontsize=7)
        axes[1][j].set_ylabel("phi [rad]", fontsize=7)
        axes[1][j].tick_params(labelsize=6)
    axes[0][0].legend(fontsize=6, loc="center")
    # the passes need not have the same rays: compare the two boundaries as curves (Hausdorff)
    pa, pb = (np.array([p[0] for p in passes[sg]]) for sg in (1.0, -1.0))
    du = max(float(dist_to_polyline(pa, pb).max()), float(dist_to_polyline(pb, pa).max()))
    fig.suptitle("Figure 5-3: M3 at C, 5 <= l_i <= 20, rays from (10, 25) with the +phi and -phi "
                 f"modifications (5.8)\n(grey: maximal workspace by the chord method, voids white)\nthe x-y paths lie "
                 f"within {du:.1e} of each other ({du / full.diameter:.1e} of the diameter), the orientations differ",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, metavar="DIR")
    ap.add_argument("--solver", default="lfopc", choices=("lfopc", "ipopt"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    s = args.solver
    two = ["two_leg_L1", "two_leg_L2", "two_leg_L3"]
    grid_figure([["two_leg_L1"]], "ray", s, out / "figure_2-10.png", "Figure 2-10: L1, ray method (the thesis shows one of its two parts)", 4)
    grid_figure([two], "ray", s, out / "figure_2-11.png", "Figure 2-11: L1, L2, L3, ray method")
    variations = json.loads((MODELS / "variations.json").read_text())
    for fig in ("3-3", "3-4", "3-5", "3-6"):
        v = variations[fig]
        grid_figure(v["rows_top_to_bottom"], "ray", s, out / f"figure_{fig}.png",
                    f"Figure {fig}: {v['x_leg']}.{v['limit']} -25%/0/+25% left to right, "
                    f"{v['y_leg']}.{v['limit']} bottom to top (ray method, + radiating point)")
    grid_figure([["haug_nonconvex"]], "ray", s, out / "figure_3-7.png", "Figure 3-7: non-convexity", 4)
    grid_figure([["two_leg_L1"]], "chord", s, out / "figure_4-6.png", "Figure 4-6: L1, chord method (the thesis shows one of its two parts)", 4)
    grid_figure([two], "chord", s, out / "figure_4-7.png", "Figure 4-7: L1, L2, L3, chord method")
    grid_figure([[f"merlet_M{k}_centroid" for k in (1, 2)], [f"merlet_M{k}_centroid" for k in (3, 4)]],
                "chord", s, out / "figure_4-9.png", "Figure 4-9: M1-M4, working point at the centroid "
                                                  "(chord method, P-I points i)", 4)
    grid_figure([["merlet_M3_C_fig5-2"]], "ray", s, out / "figure_5-2.png",
                "Figure 5-2: M3, working point C, 5 <= l_i <= 20 (ray method)", 4)
    figure_5_3(s, out / "figure_5-3.png")
    grid_figure([["merlet_M1_C", "merlet_M3_C"]], "ray", s, out / "figure_5-7.png",
                "Figure 5-7: M1 and M3, working point C (ray method)", 4)
    grid_figure([["merlet_M2_C", "merlet_M4_C"]], "chord", s, out / "figure_5-8.png",
                "Figure 5-8: M2 and M4, working point C (chord method)", 4)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
