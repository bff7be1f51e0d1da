"""Object files: the format is enforced with messages that name the file and the fix."""

import shutil

import numpy as np
import pytest

from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.objects import ObjectFileError, add_object, discover, load_object_spec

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
