"""Build an ``ecolc_model.lane_change.Vehicles`` set from plain lists (lane-change model tests)."""
import numpy as np

from ecolc_model import lane_change_vehicles as lcv


def vehicles(lanes, positions, speeds, ids=None, memory=None) -> "lcv.Vehicles":
    """Vehicles sorted as the model keeps them; no CV flags, zero benefit memory unless given."""
    n = len(lanes)
    return lcv.Vehicles(np.asarray(lanes, np.int64), np.asarray(positions, float),
                        np.asarray(speeds, float),
                        np.asarray(ids if ids is not None else [""] * n, dtype=object),
                        np.zeros(n, bool),
                        np.zeros((n, 2)) if memory is None else np.asarray(memory, float)).sorted()
