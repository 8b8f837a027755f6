"""Planner spec validation: clear errors naming the field."""

import copy
import dataclasses
import re

import pytest
import yaml

from fabgen.spec import MAX_BOXES, MAX_OBSTACLES, MAX_PLANES, SPECS_DIR, SpecError, load_spec, parse_spec

BASE = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())


def _bad(mutate, match):
    d = copy.deepcopy(BASE)
    mutate(d)
    with pytest.raises(SpecError, match=match):
        parse_spec(d)


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7"])
def test_shipped_specs_load(name):
    s = load_spec(name)
    assert s.name == name and s.max_obstacles == 10 and s.goal.size == 6
    assert len(s.sphere_pairs()) >= 1


def test_panda_spec_matches_reference_collision_setup():
    s = load_spec("panda")
    at_origin = {c.link: c.radius for c in s.obstacle_spheres() if c.offset == (0, 0, 0)}
    assert at_origin == {"panda_link4": 0.1, "panda_link5": 0.08, "panda_link7": 0.08, "panda_link8": 0.1,
                         "panda_hand": 0.08}
    assert [c.link for c in s.obstacle_spheres() if c.offset != (0, 0, 0)] == ["panda_link5", "panda_link5"]
    assert s.self_collision_pairs == [("panda_hand", "panda_link2"), ("panda_hand", "panda_link4")]


def test_unknown_link_lists_valid_links():
    _bad(lambda d: d["collision_spheres"][1].update(link="panda_link99"),
         r"collision_spheres\[1\]\.link: unknown link 'panda_link99'; valid links: .*panda_link4")
    _bad(lambda d: d["goal"].update(link="gripper"), r"goal\.link: unknown link 'gripper'")


def test_bad_values_name_their_field():
    _bad(lambda d: d["collision_spheres"][1].update(radius=-0.1), r"collision_spheres\[1\]\.radius: must be > 0")
    _bad(lambda d: d.update(max_obstacles=-2), r"max_obstacles: expected an integer >= 0")
    _bad(lambda d: d.update(robot="nosuchbot"), r"robot: unknown robot 'nosuchbot'")
    _bad(lambda d: d.update(joints=["panda_joint1", "bogus"]), r"robot: unknown joint\(s\) 'bogus'")
    _bad(lambda d: d.update(colision_spheres=[]), r"spec: unknown key\(s\) colision_spheres")
    _bad(lambda d: d["goal"]["orientation"].update(axis=[0, 0, 0]), r"goal\.orientation\.axis: must be a non-zero")
    _bad(lambda d: d["self_collision_pairs"].append(["panda_hand", "panda_link1"]),
         r"self_collision_pairs\[2\]: link 'panda_link1' has no collision sphere")
    _bad(lambda d: d.update(name="my planner"), r"name: must be a C identifier")
    _bad(lambda d: d.pop("goal"), r"missing required key\(s\) goal")


def test_malformed_yaml_and_missing_file(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("robot: panda\ngoal: {link: panda_hand\n")
    with pytest.raises(SpecError, match="malformed YAML"):
        load_spec(p)
    with pytest.raises(SpecError, match="does not exist.*panda"):
        load_spec(tmp_path / "nope.yaml")
    (tmp_path / "empty.yaml").write_text("")
    with pytest.raises(SpecError, match="empty"):
        load_spec(tmp_path / "empty.yaml")


def test_robot_from_a_urdf_path_relative_to_the_spec(tmp_path):
    import shutil

    from fabgen.robot import available_robots

    (tmp_path / "robots").mkdir()
    shutil.copy(available_robots()["ur5"], tmp_path / "robots" / "my_arm.urdf")
    (tmp_path / "specs").mkdir()
    spec_file = tmp_path / "specs" / "arm.yaml"
    spec_file.write_text("robot: ../robots/my_arm.urdf\ngoal: {link: tool0}\n"
                         "collision_spheres: [{link: wrist_3_link, radius: 0.08}]\n")
    s = load_spec(spec_file)
    assert s.name == "arm" and s.robot == str(tmp_path / "robots" / "my_arm.urdf")
    from fabgen.spec import load_robot_for

    assert load_robot_for(s).dof == 6


def test_empty_joint_list_is_refused():
    _bad(lambda d: d.update(joints=[]), r"^joints: the list is empty; name at least one joint")


def test_sphere_on_an_unknown_link_names_the_sphere_not_a_pair():
    # the pairs name panda_hand, whose only sphere is the misspelt one: the sphere is the error
    _bad(lambda d: d["collision_spheres"][4].update(link="panda_hnd"),
         r"^collision_spheres\[4\]\.link: unknown link 'panda_hnd'; valid links: .*panda_hand")
    _bad(lambda d: d["self_collision_pairs"].append(["panda_hand", "nowhere"]),
         r"^self_collision_pairs\[2\]: unknown link 'nowhere'; valid links: ")


def test_duplicate_spheres_and_pairs_are_refused():
    _bad(lambda d: d["collision_spheres"].append({"link": "panda_link4", "radius": 0.1, "offset": [0, 0, 0]}),
         r"^collision_spheres\[8\]: duplicate of collision_spheres\[0\] \(same link, radius and offset\)")
    _bad(lambda d: d["collision_spheres"].append({"link": "panda_link5", "radius": 0.06, "offset": [0, 0.075, 0],
                                                  "obstacles": False}),
         r"^collision_spheres\[8\]: duplicate of collision_spheres\[5\]")
    _bad(lambda d: d["self_collision_pairs"].append(["panda_hand", "panda_link2"]),
         r"^self_collision_pairs\[2\]: \[panda_hand, panda_link2\] is a duplicate of self_collision_pairs\[0\]")
    _bad(lambda d: d["self_collision_pairs"].append(["panda_link4", "panda_hand"]),
         r"^self_collision_pairs\[2\]: \[panda_link4, panda_hand\] is the reverse of self_collision_pairs\[1\]; "
         "a pair counts both ways")
    _bad(lambda d: d["self_collision_pairs"].append(["panda_link2", "panda_link2"]),
         r"^self_collision_pairs\[2\]: \[panda_link2, panda_link2\]: a link cannot collide with itself")
    # a sphere of another radius or offset on the same link is a different sphere
    d = copy.deepcopy(BASE)
    d["collision_spheres"].append({"link": "panda_link4", "radius": 0.05, "offset": [0, 0, 0.1]})
    assert len(parse_spec(d).collision_spheres) == len(BASE["collision_spheres"]) + 1


@pytest.mark.parametrize("n", [MAX_OBSTACLES + 1, 10**12])
def test_max_obstacles_is_bounded(n):
    _bad(lambda d: d.update(max_obstacles=n), rf"^max_obstacles: must be at most {MAX_OBSTACLES} obstacle slots, "
                                              rf"got {n}")


@pytest.mark.parametrize("field, limit, kind", [("max_planes", MAX_PLANES, "plane"), ("max_boxes", MAX_BOXES, "box")])
def test_plane_and_box_slots_are_bounded_integers(field, limit, kind):
    _bad(lambda d: d.update({field: limit + 1}), rf"^{field}: must be at most {limit} {kind} slots, got {limit + 1}")
    for bad in (-1, 1.5, "2", True):
        _bad(lambda d: d.update({field: bad}), rf"^{field}: expected an integer >= 0")
    d = copy.deepcopy(BASE)
    d.pop(field)
    assert getattr(parse_spec(d), field) == 0           # the family is compiled out by default
    d[field] = limit
    assert getattr(parse_spec(d), field) == limit
    with pytest.raises(SpecError, match=rf"{field}: must be at most"):
        dataclasses.replace(parse_spec(d), **{field: limit + 1})


def test_world_slots_need_an_obstacle_sphere():
    def no_obstacle_spheres(d):
        d.update(max_obstacles=0, max_planes=1, max_boxes=0)
        for sphere in d["collision_spheres"]:
            sphere["obstacles"] = False
    _bad(no_obstacle_spheres, r"^collision_spheres: obstacle avoidance is on but no sphere has obstacles: true")


def test_max_obstacles_bound_holds_for_overrides():
    import dataclasses

    from fabgen.codegen.build import build_planner
    from fabgen.fabric import build_tree

    d = copy.deepcopy(BASE)
    d["max_obstacles"] = MAX_OBSTACLES   # the bound itself is a valid spec
    spec = parse_spec(d)
    assert spec.max_obstacles == MAX_OBSTACLES
    with pytest.raises(SpecError, match="max_obstacles: must be at most"):
        dataclasses.replace(spec, max_obstacles=MAX_OBSTACLES + 1)
    with pytest.raises(SpecError, match="max_obstacles: must be at most"):
        build_tree(spec, max_obstacles=10**12)
    with pytest.raises(SpecError, match="max_obstacles: must be at most"):
        build_planner(spec, out_dir="unused", max_obstacles=MAX_OBSTACLES + 1)
    for bad in (1.5, True, "3"):
        _bad(lambda d: d.update(max_obstacles=bad), r"^max_obstacles: expected an integer >= 0")


def test_yaml_aliases_tags_and_size_are_refused(tmp_path):
    """A spec is plain data: no aliases (a few lines could expand exponentially), no Python tags,
    at most 1 MiB."""
    base = (SPECS_DIR / "panda.yaml").read_text()
    cases = {
        "alias.yaml": base + "\nx: &s {link: panda_hand, radius: 0.1}\ny: [*s, *s]\n",
        "tag.yaml": base + "\nname: !!python/object/apply:os.system [touch pwned]\n",
        "big.yaml": base + "#" * (1 << 20),
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
    with pytest.raises(SpecError, match="aliases .* are not allowed"):
        load_spec(tmp_path / "alias.yaml")
    with pytest.raises(SpecError, match="malformed YAML"):
        load_spec(tmp_path / "tag.yaml")
    with pytest.raises(SpecError, match="more than the 1048576 a spec file may have"):
        load_spec(tmp_path / "big.yaml")
    assert not (tmp_path / "pwned").exists()


def test_max_acceleration_is_a_positive_number():
    base = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    assert parse_spec(base).max_acceleration == 1e4
    assert parse_spec({**base, "max_acceleration": 50}).max_acceleration == 50.0
    for bad, pattern in ((0, "must be > 0"), (-5, "must be > 0"), ("fast", "expected a number"),
                         (float("inf"), "finite"), (True, "expected a number")):
        with pytest.raises(SpecError, match=rf"max_acceleration: .*{pattern}"):
            parse_spec({**base, "max_acceleration": bad})


def test_file_errors_are_one_line_naming_the_place(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: panda\ngoal: [\n")
    with pytest.raises(SpecError) as e:
        load_spec(bad)
    assert str(e.value).startswith(f"{bad}:3:1: malformed YAML") and "\n" not in str(e.value)
    alias = tmp_path / "alias.yaml"
    alias.write_text("robot: panda\nx: &s {a: 1}\ny: [*s]\n")
    with pytest.raises(SpecError, match=r"alias\.yaml:3:5: malformed YAML: aliases") as e:
        load_spec(alias)
    assert "\n" not in str(e.value)
    with pytest.raises(SpecError, match="is a folder; give a YAML path"):
        load_spec(tmp_path)
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(b"robot: \xff\n")
    with pytest.raises(SpecError, match="not UTF-8 text .byte 0xff at offset 7."):
        load_spec(latin)


def test_a_joint_listed_twice_is_named():
    base = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    joints = base["joints"] + [base["joints"][2]]
    with pytest.raises(SpecError, match=r"joint\(s\) 'panda_joint3' listed more than once in joints"):
        parse_spec({**base, "joints": joints})


def test_a_number_yaml_reads_as_text_is_refused_with_the_spelling_it_reads(tmp_path):
    """PyYAML (YAML 1.1) reads ``1.0e30`` and ``1e30`` as text (a float needs a dot and a signed exponent): the
    error names the field and the spelling that is a number, which then loads; a quoted number is told to lose
    its quotes."""
    text = (SPECS_DIR / "panda.yaml").read_text()
    for written, hint in (("1.0e30", "write 1.0e+30"), ("1e4", "write 10000.0"), ("'500'", "without quotes")):
        path = tmp_path / "spec.yaml"
        path.write_text(f"{text}\nmax_acceleration: {written}\n")
        with pytest.raises(SpecError, match=rf"max_acceleration: expected a number, got the text .*; .*{re.escape(hint)}"):
            load_spec(path)
    path.write_text(f"{text}\nmax_acceleration: 1.0e+30\n")
    assert load_spec(path).max_acceleration == 1e30
