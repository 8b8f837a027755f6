"""Convex props (fabgen/mesh.py) and the ``perceived`` scenario that holds them: a prop's exact distance is
MuJoCo's distance of its mesh geom, its cover holds it, bad props are refused naming the field, and the
perceived scenario has the objects it documents, in the simulator's scene and clearance, round-tripping through
its file form."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from fabgen.mesh import MeshError, Prop
from fabgen.scenarios.files import scenario_from_dict
from fabgen.scenarios.scenario import ScenarioError, make_scenario
from fabgen.sim.episode import _robot, _spec_key, simulator_for
from fabgen.sim.metrics import clearance
from fabgen.spec import load_spec
from fabgen.world import by_port

PROPS = [Prop("cone", (0.1, 0.25, 8), (0.5, 0.1, 0.0), 0.3), Prop("prism", (0.08, 0.2, 6), (0.4, -0.2, 0.1), 1.0),
         Prop("rock", (0.12, 4), (0.6, 0.0, 0.5))]


@pytest.mark.parametrize("prop", PROPS, ids=[p.shape for p in PROPS])
def test_the_distance_is_mujocos_of_the_mesh_geom(prop):
    vertices, faces = prop.mesh()
    spec = mujoco.MjSpec()
    spec.add_mesh(name="m", uservert=vertices.ravel().tolist(), userface=faces.ravel().tolist())
    spec.worldbody.add_geom(name="prop", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="m")
    probe = spec.worldbody.add_body(name="probe", mocap=True)
    probe.add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    outside = inside = 0
    for _ in range(300):
        p = np.array(prop.position) + rng.uniform(-0.3, 0.3, 3) + [0.0, 0.0, 0.1]
        data.mocap_pos[0] = p
        mujoco.mj_forward(model, data)
        theirs = mujoco.mj_geomDistance(model, data, model.geom("prop").id, model.geom("ball").id, 10.0,
                                        np.zeros(6)) + 0.01
        ours = float(prop.distance(p))
        if ours >= 0:
            outside += 1
            assert ours == pytest.approx(theirs, abs=1e-6)
        else:
            inside += 1
            assert theirs < 0.01   # MuJoCo: in contact
    assert outside > 200
    # the vertices lie on the surface, the centroid inside
    np.testing.assert_allclose(prop.distance(vertices), 0.0, atol=1e-12)
    assert prop.distance(vertices.mean(axis=0)) < 0


@pytest.mark.parametrize("prop", PROPS, ids=[p.shape for p in PROPS])
def test_the_cover_box_holds_the_prop(prop):
    box = by_port("boxes")
    vertices, _ = prop.mesh()
    assert np.all(box.distance(vertices, prop.cover()) <= 1e-12)
    # and is tight: some vertex on each face of the cover
    assert np.sum(np.abs(box.distance(vertices, prop.cover())) < 1e-9) >= 3


def test_bad_props_name_the_field():
    with pytest.raises(MeshError, match="shape: expected one of cone, prism, rock, got 'torus'"):
        Prop("torus", (0.1,), (0, 0, 0))
    with pytest.raises(MeshError, match=r"size of a cone: expected 3 numbers \(radius, height, sides\)"):
        Prop("cone", (0.1, 0.2), (0, 0, 0))
    with pytest.raises(MeshError, match="prism sides: an integer in 3 .. 64"):
        Prop("prism", (0.1, 0.2, 2), (0, 0, 0))
    with pytest.raises(MeshError, match="rock radius: must be a finite number > 0"):
        Prop("rock", (-0.1, 3), (0, 0, 0))


SPEC = load_spec("panda")
ROBOT = _robot(SPEC, _spec_key(SPEC))


def test_the_perceived_scenario_has_what_it_documents():
    sc = make_scenario("perceived", ROBOT, 3, spec=SPEC)
    assert sc == make_scenario("perceived", ROBOT, 3, spec=SPEC)   # deterministic
    assert len(sc.obstacles) == 2 and len(sc.boxes) == 2 and [p.shape for p in sc.props] == ["cone", "rock"]
    assert len(sc.obstacles) + len(sc.boxes) + len(sc.props) >= 6
    t = np.linspace(0, 20, 2001)
    speeds = np.linalg.norm(sc.obstacle_states(t)[:, :, 4:7], axis=-1).max(axis=0)
    assert np.all((speeds >= 0.1 - 1e-9) & (speeds <= 0.3 + 1e-9))   # both move, at 0.1 .. 0.3 m/s
    assert sc.table is not None and sc.goal[2] == pytest.approx(0.14) and sc.direction == (0.0, 0.0, -1.0)
    # the planner is told the props as their covering boxes; the file form keeps the props themselves
    assert len(sc.box_rows()) == 4 and sc.counts()["boxes"] == 4 and len(sc.scene_box_rows()) == 2
    back = scenario_from_dict(sc.to_dict(), ROBOT, spec=SPEC)
    assert back.props == sc.props and back.boxes == sc.boxes and back == sc
    with pytest.raises(ScenarioError, match=r"props\[0\].shape: expected one of cone, prism, rock"):
        scenario_from_dict({**sc.to_dict(), "props": [{"shape": "torus", "size": [1], "position": [0, 0, 0]}]},
                           ROBOT, spec=SPEC)


def test_props_are_in_the_scene_and_its_clearance():
    sc = make_scenario("perceived", ROBOT, 0, spec=SPEC)
    sim = simulator_for(SPEC, sc)
    model = sim.scene.model
    for i, prop in enumerate(sc.props):
        g = model.geom(f"prop{i}")
        assert g.type[0] == mujoco.mjtGeom.mjGEOM_MESH and sim.scene.geom_labels[g.id] == f"prop {i} ({prop.shape})"
    # a collision sphere just above the cone's apex: the clearance is the prop's distance, not its cover's
    cone = sc.props[0]
    apex = np.array(cone.position) + [0.0, 0.0, cone.size[1]]
    spheres = np.array([[apex + [0.03, 0.0, 0.05]]])
    got = clearance(spheres, np.array([0.02]), np.zeros((0, 4)), props=sc.props)
    assert got[0] == pytest.approx(float(cone.distance(spheres[0, 0])) - 0.02, abs=1e-12)
    assert got[0] > float(by_port("boxes").distance(spheres[0, 0], cone.cover())) - 0.02 + 1e-3
