"""Object files: the format is enforced with messages that name the file and the fix."""

import math
import shutil

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.antipodal import surface_samples
from fuzzygrasp.simulator.objects import (
    DROP_CLEARANCE_M,
    GRASPABLE_TEXT,
    LIBRARY_DIR,
    OBJECT_SETS,
    PAPER_OBJECTS,
    ObjectFileError,
    add_object,
    discover,
    load_object_spec,
    object_lowest_z,
    place_object,
    split_graspable,
)

TWO_BODIES = """<mujoco><worldbody>
  <body name="a"><geom type="box" size="0.01 0.01 0.01"/></body>
  <body name="b"><geom type="box" size="0.01 0.01 0.01"/></body>
</worldbody></mujoco>"""
NESTED = """<mujoco><worldbody>
  <body name="a"><geom type="box" size="0.01 0.01 0.01"/><body name="b"><geom type="sphere" size="0.01"/></body></body>
</worldbody></mujoco>"""
JOINT = """<mujoco><worldbody>
  <body name="a"><joint name="hinge" type="hinge"/><geom type="box" size="0.01 0.01 0.01"/></body>
</worldbody></mujoco>"""
FREEJOINT = """<mujoco><worldbody>
  <body name="a"><freejoint/><geom type="box" size="0.01 0.01 0.01"/></body>
</worldbody></mujoco>"""
NO_BODY = """<mujoco><worldbody><geom type="box" size="0.01 0.01 0.01"/></worldbody></mujoco>"""
EMPTY = """<mujoco><worldbody/></mujoco>"""
BROKEN = """<mujoco><worldbody><body name="a"><geom type="box" size=</worldbody></mujoco>"""


@pytest.mark.parametrize(
    "text, words",
    [
        (TWO_BODIES, ["2 bodies", "exactly one body", "a, b"]),
        (NESTED, ["2 bodies", "exactly one body"]),
        (JOINT, ["joint", "hinge", "remove every <joint>", "adds the free joint"]),
        (FREEJOINT, ["joint", "adds the free joint"]),
        (NO_BODY, ["no body"]),
        (EMPTY, ["no body"]),
        (BROKEN, ["not a loadable MJCF"]),
    ],
)
def test_bad_object_files_are_refused_with_a_clear_message(tmp_path, text, words):
    f = tmp_path / "bad_object.xml"
    f.write_text(text)
    with pytest.raises(ObjectFileError) as ei:
        load_object_spec(f)
    msg = str(ei.value)
    assert str(f) in msg
    for w in words:
        assert w in msg
    # the directory loader refuses it up front, before any trial
    with pytest.raises(ObjectFileError, match="bad_object.xml"):
        discover(tmp_path)


def test_user_directory_of_objects(tmp_path, box_xml):
    shutil.copy(box_xml, tmp_path / "my_box.xml")
    objs = discover(tmp_path)
    assert [o.name for o in objs] == ["my_box"]
    spec = W.build_spec()
    name = add_object(spec, objs[0].path, (0.7, 0.2, 0.5))
    w = W.compile_world(spec, name)
    jnt = w.model.body(name).jntadr[0]
    assert w.model.jnt_type[jnt] == 0  # mjJNT_FREE, added by the simulator
    assert np.allclose(w.data.body(name).xpos[:2], [0.7, 0.2], atol=1e-6)


def test_missing_dir_and_empty_dir(tmp_path):
    with pytest.raises(ObjectFileError, match="directory"):
        discover(tmp_path / "nope")
    with pytest.raises(ObjectFileError, match="no .xml"):
        discover(tmp_path)


MARKED = """<mujoco><custom><text name="fuzzygrasp:graspable" data="{data}"/></custom>
<worldbody><body name="a"><geom type="box" size="0.01 0.01 0.01"/></body></worldbody></mujoco>"""
NO_MARK = """<mujoco><worldbody><body name="a"><geom type="box" size="0.01 0.01 0.01"/></body></worldbody></mujoco>"""


def test_a_not_graspable_mark_is_read_and_split_off(tmp_path):
    (tmp_path / "wide.xml").write_text(MARKED.format(data="no: 90 mm across"))
    (tmp_path / "fine.xml").write_text(MARKED.format(data="yes"))
    (tmp_path / "plain.xml").write_text(NO_MARK)
    objs = discover(tmp_path)
    assert [(o.name, o.graspable, o.not_graspable) for o in objs] == [
        ("fine", True, ""),
        ("plain", True, ""),
        ("wide", False, "90 mm across"),
    ]
    graspable, marked = split_graspable(objs)
    assert [o.name for o in graspable] == ["fine", "plain"]
    assert [o.name for o in marked] == ["wide"]


@pytest.mark.parametrize("data", ["maybe", "no:", "no:   ", "No: too wide"])
def test_a_bad_mark_is_refused_naming_the_file_and_the_field(tmp_path, data):
    f = tmp_path / "odd.xml"
    f.write_text(MARKED.format(data=data))
    with pytest.raises(ObjectFileError) as ei:
        discover(tmp_path)
    assert str(f) in str(ei.value)
    assert GRASPABLE_TEXT in str(ei.value)
    assert 'must be "yes" or "no: REASON"' in str(ei.value)


def test_the_object_sets_by_name():
    assert OBJECT_SETS == ("builtin", "paper", "library")
    assert len(discover("builtin")) == 9
    assert [o.name for o in discover("paper")] == list(PAPER_OBJECTS)
    library = discover("library")
    assert len(library) >= 30 and all(o.path.parent == LIBRARY_DIR for o in library)
    with pytest.raises(ObjectFileError, match="'library'"):
        discover("no_such_set")


GEOMS = {
    "box": 'type="box" size="{a} {b} {c}"',
    "cylinder": 'type="cylinder" size="{a} {b}"',
    "capsule": 'type="capsule" size="{a} {b}"',
    "ellipsoid": 'type="ellipsoid" size="{a} {b} {c}"',
    "sphere": 'type="sphere" size="{a}"',
}


@settings(max_examples=30, deadline=None)
@given(
    st.sampled_from(sorted(GEOMS)),
    st.tuples(*[st.floats(0.005, 0.05)] * 3),
    st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1),
    st.floats(-math.pi, math.pi),
)
def test_placing_sets_the_lowest_point_just_above_the_table(tmp_path_factory, kind, size, quat, yaw):
    a, b, c = size
    q = " ".join(f"{v:.6f}" for v in np.asarray(quat) / np.linalg.norm(quat))
    geom = GEOMS[kind].format(a=a, b=b, c=c)
    f = tmp_path_factory.mktemp("o") / "tilted.xml"
    f.write_text(
        f'<mujoco><worldbody><body name="t"><geom {geom} pos="0.01 0 0.02" quat="{q}"/></body></worldbody></mujoco>'
    )
    spec = mujoco.MjSpec.from_file(str(W.SCENE_XML))
    body = add_object(spec, f, (0.68, 0.17, yaw))
    model = spec.compile()
    data = mujoco.MjData(model)
    place_object(model, data, body, 0.68, 0.17, yaw, W.TABLE_TOP_Z)
    lowest = object_lowest_z(model, data, body)
    assert lowest == pytest.approx(W.TABLE_TOP_Z + DROP_CLEARANCE_M, abs=1e-9)
    # an independent measure: the lowest of the geom's surface samples lies no lower, and close
    points, _ = surface_samples(model, data, body, spacing_m=0.0005)
    assert lowest - 1e-9 <= points[:, 2].min() <= lowest + 0.0005
