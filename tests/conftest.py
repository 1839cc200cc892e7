"""Helpers shared by the test modules."""
import json
import pathlib

import numpy as np

REFERENCE = json.loads((pathlib.Path(__file__).resolve().parents[1] / "mjvar" / "data" /
                        "pybullet_locomotion.json").read_text())


def pybullet_parts(name: str) -> int:
    """How many parts PyBullet's floor position averages over (the floor included)."""
    return REFERENCE["robots"][name]["static"]["parts_in_progress_mean"]


def floor_position(physics) -> np.ndarray:
    """PyBullet's floor position (x, y), from the raw MuJoCo state: the mean over the model's
    part sites (link centres of mass, joint links) and the floor at the origin, counted by
    mjvar's one parts rule (test_fidelity holds that count to PyBullet's)."""
    from mjvar.tasks import robots
    ids = robots.part_sites(physics.model.ptr)
    return physics.data.site_xpos[ids, :2].sum(axis=0) / robots.n_parts(ids)
