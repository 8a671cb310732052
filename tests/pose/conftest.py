"""Session fixtures of the pose tests (the scenes themselves are in `core.synthetic.scenes`)."""
from __future__ import annotations

import pytest

from core.synthetic.scenes import frame_records, interpolator_for, make_rig_scene, marks_by_image


@pytest.fixture(scope="session")
def solved_drive():
    """The 20 s drive with a front and a back camera, solved once: (scene, interpolator, {camera: solution})."""
    from core.pose.rig_solve import collect_observations, solve_rig_camera

    scene = make_rig_scene(seed=0)
    interpolator = interpolator_for(scene.drive)
    observations, warnings = collect_observations(frame_records(scene), marks_by_image(scene.marks), scene.gcps)
    assert warnings == []
    solutions = {name: solve_rig_camera(scene.camera, scene.nominal[name], obs, interpolator.vehicle_poses)
                 for name, obs in observations.items()}
    return scene, interpolator, solutions
