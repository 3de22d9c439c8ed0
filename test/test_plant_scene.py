"""Scene YAML: objects, tool, payload and held joints; bad input refused with a reason."""

import pytest

from pandahrc.plant.scene import SceneConfig, SceneError, build_scene


def test_objects_tool_payload_and_holds_are_built():
    scene = build_scene(
        {
            "objects": [
                {"name": "box", "type": "box", "size": [0.1, 0.1, 0.05], "pos": [0.5, 0, 0.05]},
                {"name": "head", "type": "sphere", "size": [0.1], "pos": [0.3, 0.4, 0.6], "movable": True},
            ],
            "tool": {"name": "peg", "type": "cylinder", "size": [0.008, 0.04], "pos": [0, 0, 0.1034]},
            "payload": {"mass": 0.5},
            "hold_joints": {7: 1.5708},
        }
    )
    m = scene.model
    assert m.geom("box").bodyid[0] == 0
    assert m.geom("peg").bodyid[0] == m.body("panda_hand").id
    assert scene.mocap_ids == {"head": 0}
    assert m.neq == 1
    assert m.body("payload").mass[0] == pytest.approx(0.5)


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"objects": [{"name": "a", "type": "cone", "size": [1]}]}, "type 'cone'"),
        ({"objects": [{"name": "a", "type": "box", "size": [1, 1]}]}, "3 positive"),
        ({"objects": [{"name": "a", "type": "sphere", "size": [-1]}]}, "positive"),
        ({"objects": [{"type": "sphere", "size": [1]}]}, "needs 'name'"),
        (
            {"objects": [{"name": "a", "type": "sphere", "size": [1], "quat": [1, 1, 0, 0]}]},
            "unit quaternion",
        ),
        ({"hold_joints": {8: 0.0}}, "not in 1..7"),
        ({"payload": {"mass": -1}}, "mass must be >= 0"),
        (
            {
                "objects": [
                    {"name": "a", "type": "sphere", "size": [1]},
                    {"name": "a", "type": "sphere", "size": [1]},
                ]
            },
            "unique",
        ),
    ],
)
def test_bad_scenes_are_refused_with_a_reason(spec, match):
    with pytest.raises(SceneError, match=match):
        SceneConfig.from_mapping(spec)
