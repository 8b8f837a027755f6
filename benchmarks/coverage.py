"""How far the shipped specs' collision primitives leave their robot's collision geometry uncovered.

For each shipped spec (``fabgen/specs/``) and each moving link of its reduced robot with collision geometry
(the URDF's ``<collision>`` shapes as :func:`fabgen.spheres.read_link_geometry` reads them, the geometry the
simulator's contacts use): every mesh vertex, every box corner and 2000 area-weighted surface points
(:func:`fabgen.spheres.fit.surface_points`) in the link frame, and for each point its distance outside the union
of the spec's spheres that avoid obstacles (not those for self-collision only) and capsules that move with the
link (on any link the same joint carries: fixed relative to it at every pose). Per spec: the links no primitive moves with (all their points uncovered), the worst point over
the other links (which link, mm outside), the share of vertices more than 5 mm outside (those of the bare links
included), and per link the worst vertex.

Target: the worst mesh vertex at most 5 mm outside the primitives, on every moving link. Prints a table with each
spec's pass or miss and writes ``benchmarks/results/coverage.json``.

    python benchmarks/coverage.py [--specs panda ur5 ...] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np
import pinocchio as pin

from fabgen.spec import load_robot_for, load_spec
from fabgen.spheres import read_link_geometry
from fabgen.spheres.fit import surface_points
from fabgen.spheres.proposals import carrier_joint
from fabgen.world import by_port

RESULTS = Path(__file__).parent / "results" / "coverage.json"
SPECS = ("panda", "ur5", "xarm7", "iiwa7", "boxer_panda")
#: the target: the worst vertex at most this far outside the primitives [m]
TARGET = 0.005
SURFACE_POINTS = 2000
#: the capsule world kind: its point distance is a robot capsule's too
CAPSULE = by_port("capsules")


def outside(robot, spec, link: str, points: np.ndarray) -> np.ndarray:
    """Distance [m] of ``points`` (link frame) outside the spec's obstacle primitives that move with ``link`` (<= 0:
    covered); ``inf`` where there are none."""
    to_link = robot.model.frames[robot.frame_id(link)].placement.inverse()
    d = np.full(len(points), np.inf)
    for s in spec.collision_spheres:
        if s.obstacles and carrier_joint(robot, s.link) == carrier_joint(robot, link):
            c = (to_link * robot.model.frames[robot.frame_id(s.link)].placement).act(np.array(s.offset, float))
            d = np.minimum(d, np.linalg.norm(points - c, axis=1) - s.radius)
    for c in spec.collision_capsules:
        if carrier_joint(robot, c.link) == carrier_joint(robot, link):
            X = to_link * robot.model.frames[robot.frame_id(c.link)].placement
            row = np.r_[X.act(np.array(c.start, float)), X.act(np.array(c.end, float)), c.radius]
            d = np.minimum(d, CAPSULE.distance(points, row))
    return d


def measure(name: str) -> dict:
    spec = load_spec(name)
    robot = load_robot_for(spec)
    geometry = read_link_geometry(robot.urdf, robot.link_names)
    rng = np.random.default_rng(0)
    links, worst, vertices_total, vertices_far, bare = [], None, 0, 0, []
    for link, g in geometry.items():
        if carrier_joint(robot, link) == 0:   # fixed to the world: nothing to avoid
            continue
        corners = [s.corners() for s in g.shapes if s.kind in ("mesh", "box")]
        vertices = np.concatenate(corners) if corners else np.zeros((0, 3))
        surface = surface_points(g.shapes, rng, SURFACE_POINTS)
        dv, ds = outside(robot, spec, link, vertices), outside(robot, spec, link, surface)
        if not np.isfinite(ds).all():   # no primitive moves with the link
            bare.append(link)
            vertices_total += len(dv)
            vertices_far += len(dv)
            continue
        row = {"link": link, "vertices": len(vertices),
               "worst_vertex_m": float(dv.max()) if len(dv) else None,
               "worst_surface_m": float(ds.max()),
               "vertices_beyond_target": int((dv > TARGET).sum())}
        links.append(row)
        vertices_total += len(dv)
        vertices_far += row["vertices_beyond_target"]
        w = max(x for x in (row["worst_vertex_m"], row["worst_surface_m"]) if x is not None)
        if worst is None or w > worst[1]:
            worst = (link, w)
    return {"spec": name, "spheres": len(spec.collision_spheres), "capsules": len(spec.collision_capsules),
            "links": links, "links_without_primitives": bare, "worst_link": worst[0], "worst_m": worst[1],
            "share_of_vertices_beyond_target": vertices_far / max(vertices_total, 1),
            "pass": bool(worst[1] <= TARGET and not bare)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--specs", nargs="+", default=list(SPECS), help="shipped specs or spec files [the shipped]")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file to write")
    args = ap.parse_args()
    rows = [measure(name) for name in args.specs]
    print(f"{'spec':<14} {'spheres':>7} {'capsules':>8} {'worst [mm]':>10} {'link':<18} {'vertices > 5 mm':>15}  "
          "target <= 5 mm (and a primitive on every moving link)")
    for r in rows:
        print(f"{r['spec']:<14} {r['spheres']:>7} {r['capsules']:>8} {1e3 * r['worst_m']:>10.1f} {r['worst_link']:<18} "
              f"{100 * r['share_of_vertices_beyond_target']:>14.1f}%  {'pass' if r['pass'] else 'MISS'}")
        if r["links_without_primitives"]:
            print(f"    no primitive moves with: {', '.join(r['links_without_primitives'])}")
        for x in r["links"]:
            if x["worst_vertex_m"] is not None and x["worst_vertex_m"] > TARGET:
                print(f"    {x['link']}: worst vertex {1e3 * x['worst_vertex_m']:.1f} mm outside, "
                      f"{x['vertices_beyond_target']} of {x['vertices']} vertices beyond 5 mm")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": {"platform": platform.platform(), "pinocchio": pin.__version__},
                               "target_m": TARGET, "rows": rows}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
