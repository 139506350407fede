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
``sim.get_agent_state()`` habitat-lab's AgentState; ``agnav.Simulator`` is
habitat-lab's HabitatSim too (agnav.simulator). ``agnav.vlnce`` holds
habitat-lab's Env, RLEnv, VectorEnv, registry and task classes, so VLN-CE
harnesses port by changing their imports (docs/porting.md).
"""
from typing import Any, Dict, Optional, Sequence

from . import habitat, rotations  # noqa: F401
from ._agnav import Dataset, dtw, map_image  # noqa: F401
from ._agnav import PathFinder as _NativePathFinder  # noqa: F401
from ._agnav import score as _native_score
from .habitat import AgentState, MultiGoalShortestPath, PathFinder, ShortestPath  # noqa: F401
from .simulator import Simulator
from . import vlnce  # noqa: E402,F401 (after Simulator: the Env makes them)


def score(episode: Any, path: Sequence[Sequence[float]], stopped: bool, protocol: str = "vlnce", *,
          simulator: Any, success_distance_m: float = 3.0, dtw: str = "fast",
          moves: Optional[Sequence[int]] = None, actions: Optional[int] = None,
          collided: Optional[Sequence[bool]] = None, reference: str = "auto") -> Dict[str, float]:
    """The episode's metrics with agnav rescore's code (see agnav._agnav.score):
    ``episode`` an episode dict of ``Dataset.episodes`` or the Env's episode
    object (``env.current_episode``), ``simulator`` an agnav.Simulator of its
    scene (or the Env's ``env.sim``); the rest as the native call's."""
    if hasattr(episode, "as_dict"):
        episode = episode.as_dict()
    native = getattr(simulator, "_native", simulator)
    return _native_score(episode, path, stopped, protocol, simulator=native,
                         success_distance_m=success_distance_m, dtw=dtw, moves=moves,
                         actions=actions, collided=collided, reference=reference)


__version__ = "@PROJECT_VERSION@"  # the CMake project version, filled in by the build
__all__ = ["AgentState", "Dataset", "MultiGoalShortestPath", "PathFinder", "ShortestPath",
           "Simulator", "dtw", "habitat", "map_image", "rotations", "score", "vlnce",
           "__version__"]
