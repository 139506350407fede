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
    sim.set_agent_state(ep["start_position"], rotation=ep["start_rotation"])
    obs = sim.get_observations()          # {"rgb_0": HxWx3 uint8, "depth_0": HxW float32, ...}
    print(sim.query_depth(obs, 0, 0.5, 0.6))
"""
from ._agnav import Dataset, PathFinder, Simulator, map_image, score  # noqa: F401

__all__ = ["Dataset", "PathFinder", "Simulator", "map_image", "score"]
