"""agnav from Python: the VLN-CE simulator, pathfinder, AgenticNav tools and
metrics on the CPU, with agnav's own code.

Frames and units as habitat-sim: metres, +Y up; yaw in radians about +Y,
positive to the left (counter-clockwise seen from above); forward is
(-sin yaw, 0, -cos yaw). View k of the rig looks 360 k / N degrees to the
left of the agent.

    import agnav
    ds = agnav.Dataset("data/r2r")
    ep = ds.episodes("val_unseen")[0]
    sim = agnav.Simulator(ds, ep["scene_id"], views=4, width=512, height=512)
    sim.set_agent_state(ep["start_position"], ep["start_rotation"])
    obs = sim.get_observations()          # {"rgb_0": HxWx3 uint8, "depth_0": HxW float32, ...}
    print(sim.query_depth(obs, 0, 0.5, 0.6))

``sim.pathfinder`` is habitat-sim's PathFinder (agnav.habitat) and
``sim.get_agent_state()`` habitat-lab's AgentState.
"""
import numbers as _numbers
from typing import Optional, Union

from . import habitat, vlnce  # noqa: F401
from ._agnav import Dataset, map_image, score  # noqa: F401
from ._agnav import PathFinder as _NativePathFinder  # noqa: F401
from ._agnav import Simulator as _NativeSimulator
from .habitat import AgentState, MultiGoalShortestPath, PathFinder, ShortestPath  # noqa: F401


class Simulator(_NativeSimulator):
    """One loaded scene with agnav's rig: views at 360 k / N degrees to the left,
    a pinhole camera of hfov_deg at camera_height_m above the base. Safe from
    several threads: calls on one simulator are serialised by its lock."""

    @property
    def pathfinder(self) -> PathFinder:
        """habitat-sim's PathFinder over this scene's navmesh."""
        return PathFinder(_NativeSimulator.pathfinder.fget(self))

    def get_agent_state(self) -> AgentState:
        """habitat-lab's agent state: position (float32 [x, y, z]) and rotation
        (float32 [x, y, z, w]); ``.yaw`` in radians."""
        position, yaw = _NativeSimulator.get_agent_state(self)
        return AgentState(position, habitat.yaw_quaternion(yaw))

    def set_agent_state(self, position: habitat.Vector,
                        rotation: Optional[Union[habitat.Rotation, float]] = None, *,
                        yaw: Optional[float] = None) -> None:
        """Places the agent, as habitat-lab's set_agent_state(position,
        rotation): rotation a quaternion [x, y, z, w] or an object with
        .x .y .z .w; or yaw= radians about +Y (positive left). Not snapped."""
        if isinstance(rotation, _numbers.Real) and yaw is None:
            rotation, yaw = None, float(rotation)  # agnav's older (position, yaw)
        if rotation is not None:
            rotation = habitat.quaternion_coeffs(rotation).astype(float).tolist()
        _NativeSimulator.set_agent_state(self, list(map(float, position)), yaw=yaw,
                                         rotation=rotation)


__version__ = "@PROJECT_VERSION@"  # the CMake project version, filled in by the build
__all__ = ["AgentState", "Dataset", "MultiGoalShortestPath", "PathFinder", "ShortestPath",
           "Simulator", "habitat", "map_image", "score", "vlnce", "__version__"]
