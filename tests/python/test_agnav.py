"""`import agnav` against the agnav binary on a hidden (synthetic) scene:
the same geodesics, the same RGB bytes and millimetre depths as `agnav
render`, Habitat's motion, the dataset as ingested, the tools and metrics
with the harness's code, errors as exceptions, threads."""
import gzip
import json
import math
import os
import struct
import subprocess
import sys
import threading
import zlib

import numpy as np
import pytest

import agnav

from conftest import AGNAV, SOURCE, run_agnav  # noqa: E402 (the shared fixtures)


def read_png(path):
    """A PNG decoder for agnav's own files (8-bit RGB, 16-bit grey; no interlace)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, colour = header[:4]
    channels = {0: 1, 2: 3}[colour]
    bpp = channels * depth // 8
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], (prev[i - bpp] if i >= bpp else 0)
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    buf = b"".join(rows)
    if depth == 16:
        return np.frombuffer(buf, dtype=">u2").reshape(height, width).astype(np.uint16)
    return np.frombuffer(buf, dtype=np.uint8).reshape(height, width, channels)


def test_dataset_returns_what_was_ingested(world):
    ds, episodes = world["ds"], world["episodes"]
    assert ds.scenes() == ["synth_000"]
    assert ds.splits() == ["val"]
    source = json.loads(gzip.open(world["dir"] / "synth" / "episodes" / "val.json.gz").read())
    by_id = {e["episode_id"]: e for e in source["episodes"]}
    assert sorted(e["episode_id"] for e in episodes) == sorted(by_id)
    for e in episodes:
        s = by_id[e["episode_id"]]
        assert e["instruction"]["instruction_text"] == s["instruction"]["instruction_text"]
        assert e["start_position"] == pytest.approx(s["start_position"])
        assert e["start_rotation"] == pytest.approx(s["start_rotation"])
        assert e["goals"][0]["position"] == pytest.approx(s["goals"][0]["position"])
        assert e["goals"][0]["radius"] == pytest.approx(s["goals"][0].get("radius", 3.0))
        assert "gt" in e and len(e["gt"]["locations"]) >= 2


def test_geodesic_equals_the_cli(world):
    sim, e = world["sim"], world["episodes"][1]
    a, b = e["start_position"], e["goals"][0]["position"]
    cli = run_agnav("nav", "geodesic", "--dataset", str(world["dir"] / "ds"), "--scene", sim.scene_id,
                    "--from", ",".join(map(repr, a)), "--to", ",".join(map(repr, b)))
    assert sim.pathfinder.geodesic_distance(a, b) == pytest.approx(cli["distance_m"], abs=1e-9)
    path = sim.pathfinder.find_path(a, b)
    assert len(path) >= 2
    assert sum(math.dist(p, q) for p, q in zip(path, path[1:])) == pytest.approx(cli["distance_m"], abs=1e-6)
    snapped = sim.pathfinder.snap_point([a[0], a[1] + 0.3, a[2]])
    assert snapped[1] == pytest.approx(a[1], abs=0.05)
    assert sim.pathfinder.is_navigable(a)
    assert sim.pathfinder.island(a) == sim.pathfinder.island(b)
    far = [a[0] + 1000, a[1], a[2]]
    assert math.isinf(sim.pathfinder.geodesic_distance(a, far))
    assert all(math.isnan(x) for x in sim.pathfinder.snap_point(far))
    assert sim.pathfinder.island(far) == -1
    # habitat-sim's extras: an island's radius, the nearest boundary within the search radius.
    assert sim.pathfinder.island_radius(a) > 0.5
    assert sim.pathfinder.island_radius(far) == 0.0
    near = sim.pathfinder.distance_to_closest_obstacle(a)
    assert 0 < near <= 2.0
    assert sim.pathfinder.distance_to_closest_obstacle(a, max_search_radius=near / 2) == pytest.approx(near / 2)
    assert math.isinf(sim.pathfinder.distance_to_closest_obstacle(far))
    assert not sim.pathfinder.is_navigable([a[0], a[1] + 0.8, a[2]])
    assert sim.pathfinder.is_navigable([a[0], a[1] + 0.8, a[2]], max_y_delta=1.0)


def test_views_equal_agnav_render_byte_for_byte(world):
    sim, e = world["sim"], world["episodes"][2]
    out = world["dir"] / "render"
    x, y, z = e["start_position"]
    cli = run_agnav("render", "--dataset", str(world["dir"] / "ds"), "--scene", sim.scene_id,
                    "--pose", f"{x!r},{y!r},{z!r},37.5", "--out", str(out), "--views", "4",
                    "--width", "96", "--height", "72")
    px, py_, pz, yaw_deg = cli["pose_used"]
    sim.set_agent_state([px, py_, pz], yaw=math.radians(yaw_deg))
    obs = sim.get_observations()
    assert sorted(obs) == sorted([f"rgb_{k}" for k in range(4)] + [f"depth_{k}" for k in range(4)])
    for k, view in enumerate(cli["views"]):
        rgb, depth = obs[f"rgb_{k}"], obs[f"depth_{k}"]
        assert rgb.dtype == np.uint8 and rgb.shape == (72, 96, 3)
        assert depth.dtype == np.float32 and depth.shape == (72, 96)
        assert not rgb.flags["OWNDATA"] and rgb.base is not None  # handed over, not copied
        assert np.array_equal(read_png(view["rgb"]), rgb), f"view {k} RGB"
        mm = np.clip(np.rint(depth.astype(np.float64) * 1000), 0, 65535).astype(np.uint16)
        assert np.array_equal(read_png(view["depth"]), mm), f"view {k} depth"
    # query_depth reads the same depth at its pixel, as the harness's tool.
    q = sim.query_depth(obs, 1, 0.5, 0.5)
    assert q["depth_m"] == pytest.approx(float(obs["depth_1"][36, 48]), abs=1e-6)
    assert set(q["preview"]) >= {"execute", "theta", "rho", "reason"}
    plan = sim.plan_move(obs, 1, 0.5, 0.5)
    assert plan == q["preview"]


def test_habitat_motion(world):
    sim, pf = world["sim"], world["sim"].pathfinder
    # An open spot: forward 1 m along every heading is free.
    best = None
    for e in world["episodes"]:
        for yaw in [i * math.pi / 8 for i in range(16)]:
            p = e["start_position"]
            ahead = [p[0] - 1.2 * math.sin(yaw), p[1], p[2] - 1.2 * math.cos(yaw)]
            if pf.is_navigable(ahead) and pf.geodesic_distance(p, ahead) == pytest.approx(1.2, abs=0.01):
                best = (p, yaw)
                break
        if best:
            break
    assert best, "no open spot"
    p, yaw = best
    sim.set_agent_state(p, yaw=yaw)
    collided = [sim.step("move_forward") for _ in range(4)]
    state = sim.get_agent_state()
    q, yaw_after = state.position.tolist(), state.yaw
    assert not any(collided)
    assert math.dist([p[0], p[2]], [q[0], q[2]]) == pytest.approx(1.0, abs=1e-5)  # float32 state
    assert yaw_after == pytest.approx(yaw)
    sim.step("turn_left")
    assert math.remainder(sim.get_agent_state().yaw - yaw - math.radians(15), 2 * math.pi) == pytest.approx(0, abs=1e-6)
    sim.step("turn_right")
    sim.set_agent_state(p, rotation=[0, math.sin(yaw / 2), 0, math.cos(yaw / 2)])
    assert math.remainder(sim.get_agent_state().yaw - yaw, 2 * math.pi) == pytest.approx(0, abs=1e-6)
    moved = sim.move_to(0.0, 1.0)
    assert len(moved["path"]) == 4 and moved["collisions"] == 0 and moved["actions"] == 4
    assert math.dist(moved["path"][-1][::2], q[::2]) == pytest.approx(0, abs=1e-5)


def test_scoring_matches_rescore(world):
    """An oracle run's stored trajectory, scored from Python, gives the run's metrics."""
    d = world["dir"]
    (d / "run.yaml").write_text(f"dataset: {d / 'ds'}\nsplit: val\nrun_dir: {d / 'run'}\n"
                                "sim: {width: 96, height: 96}\npolicy: {type: oracle}\n")
    run_agnav("run", str(d / "run.yaml"))
    rescored = run_agnav("rescore", str(d / "run"))
    states = json.loads(subprocess.run([AGNAV, "export", str(d / "run"), "--format", "vlnce"],
                                       capture_output=True, text=True, check=True).stdout)
    by_id = {str(e["episode_id"]): e for e in world["episodes"]}
    for eid, trajectory in states.items():
        m = agnav.score(by_id[eid], [s["position"] for s in trajectory], trajectory[-1]["stop"],
                        simulator=world["sim"], actions=len(trajectory) - 1 + trajectory[-1]["stop"])
        want = rescored["episodes"][eid]
        for key in ("success", "oracle_success", "path_length", "distance_to_goal"):
            assert m[key] == pytest.approx(want[key], abs=1e-6), key
        assert m["ndtw"] == pytest.approx(want["ndtw"], abs=1e-6)
    with pytest.raises(ValueError, match="vlnce or opennav"):
        agnav.score(world["episodes"][0], [world["episodes"][0]["start_position"]], True,
                    protocol="habitat", simulator=world["sim"])


def test_errors_carry_agnavs_message(world, tmp_path):
    with pytest.raises(Exception, match="dataset"):
        agnav.Dataset(str(tmp_path / "none"))
    with pytest.raises(Exception, match="no_such_scene"):
        agnav.Simulator(world["ds"], "no_such_scene")
    with pytest.raises(ValueError):
        agnav.Simulator(world["ds"], "synth_000", views=0)
    with pytest.raises(ValueError, match="move_forward"):
        world["sim"].step("jump")
    with pytest.raises(KeyError, match="rgb_0"):
        world["sim"].query_depth({}, 0, 0.5, 0.5)
    with pytest.raises(ValueError, match="u, v"):
        world["sim"].query_depth(world["sim"].get_observations(), 0, 1.5, 0.5)


def test_threads_render_in_parallel_and_agree(world):
    e = world["episodes"][0]
    sims = [agnav.Simulator(world["ds"], e["scene_id"], width=64, height=64) for _ in range(2)]
    for s in sims:
        s.set_agent_state(e["start_position"], rotation=e["start_rotation"])
    results = [None, None]

    def work(i):
        results[i] = [sims[i].get_observations() for _ in range(5)]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(results[0], results[1]):
        for key in a:
            assert np.array_equal(a[key], b[key])


def test_map_image_is_a_png(world):
    e = world["episodes"][0]
    png = agnav.map_image([e["start_position"]], [e["start_position"]], e["start_position"], 0.0, size_px=128)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    path = world["dir"] / "map.png"
    path.write_bytes(png)
    assert read_png(str(path)).shape == (128, 128, 3)


def test_the_example_agent_plays_an_episode(world):
    example = os.path.join(SOURCE, "examples", "python_agent.py")
    out = subprocess.run([sys.executable, example, str(world["dir"] / "ds"), "--split", "val"],
                         capture_output=True, text=True, env=os.environ)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(result["metrics"]) >= {"success", "spl", "ndtw", "distance_to_goal"}
    assert result["decisions"] >= 1


# --- Regressions of the binding's defects (each failed before its fix). ---

def test_score_counts_collisions_and_keeps_nan_and_inf(world):
    sim, e = world["sim"], world["episodes"][0]
    start = e["start_position"]
    # Walk into a wall from the start: find a heading whose 6 m move collides.
    for k in range(16):
        sim.set_agent_state(start, yaw=k * math.pi / 8)
        moved = sim.move_to(0.0, 6.0)
        if moved["collisions"] > 0:
            break
    assert moved["collisions"] > 0
    path = [start] + moved["path"]
    flags = [False] + moved["collided"]
    m = agnav.score(e, path, True, simulator=sim, collided=flags)
    assert m["collisions"] == moved["collisions"]
    assert agnav.score(e, path, True, simulator=sim)["collisions"] == 0  # none given: none counted
    with pytest.raises(ValueError, match="collided"):
        agnav.score(e, path, True, simulator=sim, collided=flags[:-1])
    # A path that leaves the navmesh: its distance to the goal is inf, a float, not None.
    far = [start, [start[0] + 1000, start[1], start[2]]]
    m = agnav.score(e, far, True, simulator=sim)
    assert isinstance(m["distance_to_goal"], float) and math.isinf(m["distance_to_goal"])


def test_score_says_which_reference_ndtw_uses(world):
    sim, e = world["sim"], dict(world["episodes"][1])
    path = [e["start_position"]]
    with_gt = agnav.score(e, path, True, simulator=sim, reference="gt")
    assert with_gt["ndtw"] == agnav.score(e, path, True, simulator=sim)["ndtw"]
    sparse = agnav.score(e, path, True, simulator=sim, reference="reference_path")
    del e["gt"]
    with pytest.raises(ValueError, match="no gt"):
        agnav.score(e, path, True, simulator=sim, reference="gt")
    with pytest.warns(UserWarning, match="reference_path"):
        m = agnav.score(e, path, True, simulator=sim)
    assert m["ndtw"] == sparse["ndtw"]


def test_score_measures_d0_from_the_snapped_start(world):
    sim, e = world["sim"], dict(world["episodes"][2])
    run_d0 = agnav.score(e, [e["start_position"]], False, simulator=sim)
    # The same start 0.3 m above the floor: the run snaps it, so d0 (and SPL) must not move.
    lifted = dict(e, start_position=[e["start_position"][0], e["start_position"][1] + 0.3,
                                     e["start_position"][2]])
    goal = e["goals"][0]["position"]
    path = [e["start_position"], goal]
    a = agnav.score(e, path, True, simulator=sim)
    b = agnav.score(lifted, path, True, simulator=sim)
    assert b["spl"] == pytest.approx(a["spl"], abs=1e-9)
    assert run_d0["distance_to_goal"] > 0


def test_agent_state_refuses_what_is_not_a_pose(world):
    sim, p = world["sim"], world["episodes"][0]["start_position"]
    for bad in (dict(yaw=float("nan")), dict(rotation=[0, 0, 0, 0]), dict(rotation=[0, 2, 0, 2]),
                dict(yaw=0.5, rotation=[0, 0, 0, 1])):
        with pytest.raises(ValueError):
            sim.set_agent_state(p, **bad)
    sim.set_agent_state(p, rotation=[0, math.sin(0.25), 0, math.cos(0.25)])
    assert sim.get_agent_state().yaw == pytest.approx(0.5, abs=1e-6)


def test_observations_of_another_dtype_are_refused_not_cast(world):
    sim = world["sim"]
    obs = sim.get_observations()
    mm = dict(obs, depth_0=(obs["depth_0"] * 1000).astype(np.uint16))
    with pytest.raises(TypeError, match="float32"):
        sim.query_depth(mm, 0, 0.5, 0.5)
    with pytest.raises(TypeError, match="uint8"):
        sim.query_depth(dict(obs, rgb_0=obs["rgb_0"].astype(np.float64)), 0, 0.5, 0.5)
    assert isinstance(sim.query_depth(obs, 0, 0.5, 0.5)["depth_m"], float)


def test_a_huge_rho_is_capped(world):
    sim, e = world["sim"], world["episodes"][0]
    sim.set_agent_state(e["start_position"], yaw=0.0)
    moved = sim.move_to(0.0, 1e300)
    assert len(moved["path"]) == 5000


def test_one_simulator_is_safe_from_two_threads(world):
    """Calls on one Simulator are serialised: two threads moving and rendering it
    never see a torn state (each observation equals a render at some pose it was
    set to)."""
    e = world["episodes"][0]
    sim = agnav.Simulator(world["ds"], e["scene_id"], width=48, height=48, threads=1)
    poses = [(e["start_position"], k * math.pi / 2) for k in range(4)]
    expected = []
    for p, yaw in poses:
        sim.set_agent_state(p, yaw=yaw)
        expected.append(sim.get_observations()["rgb_0"])
    errors = []

    def work(i):
        try:
            for r in range(20):
                p, yaw = poses[(i + r) % 4]
                sim.set_agent_state(p, yaw=yaw)
                sim.pathfinder.geodesic_distance(p, e["goals"][0]["position"])
                rgb = sim.get_observations()["rgb_0"]
                assert any(np.array_equal(rgb, x) for x in expected)
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors


# --- agnav.habitat: habitat-sim's navigation names ---

def test_habitat_names_exist_with_habitats_arguments():
    import inspect
    pf = agnav.habitat.PathFinder
    want = {
        "find_path": ["path"], "snap_point": ["point", "island_index"],
        "is_navigable": ["pt", "max_y_delta"], "island_radius": ["pt"],
        "distance_to_closest_obstacle": ["pt", "max_search_radius"],
        "closest_obstacle_surface_point": ["pt", "max_search_radius"],
        "try_step": ["start", "end"], "try_step_no_sliding": ["start", "end"],
        "get_random_navigable_point": ["max_tries", "island_index"], "seed": ["new_seed"],
        "island_area": ["island_index"], "get_bounds": [], "get_topdown_view": ["meters_per_pixel", "height"],
    }
    for name, args in want.items():
        params = list(inspect.signature(getattr(pf, name)).parameters)[1:]
        assert params[:len(args)] == args, (name, params)
    for prop in ("is_loaded", "num_islands", "navigable_area"):
        assert isinstance(getattr(pf, prop), property), prop
    assert agnav.__version__.count(".") == 2
    s = agnav.ShortestPath()
    assert math.isinf(s.geodesic_distance) and s.points == []
    assert agnav.MultiGoalShortestPath().requested_ends == []


def _public_callables():
    """Every public class, function, method and property of agnav's modules."""
    import inspect
    seen = set()
    import enum
    import importlib
    names = ("habitat", "vlnce", "_agnav", "actions", "baselines", "config", "episodes", "follower", "geometry",
             "habitat_config", "measures", "rotations", "sensors", "simulator", "task", "vector_env")
    modules = [agnav] + [importlib.import_module(f"agnav.{n}") for n in names]
    for module in modules:
        for name, obj in vars(module).items():
            if name.startswith("_") or inspect.ismodule(obj) or id(obj) in seen:
                continue
            if not (inspect.isclass(obj) or callable(obj)) or obj.__module__ == "typing":
                continue  # a value, or a type alias such as agnav.habitat.Vector
            if not getattr(obj, "__module__", "").startswith("agnav"):
                continue  # imported from elsewhere (numpy, the standard library)
            if inspect.isclass(obj) and issubclass(obj, enum.Enum):
                seen.add(id(obj))
                yield f"{module.__name__}.{name}", obj  # its members are values
                continue
            seen.add(id(obj))
            yield f"{module.__name__}.{name}", obj
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_") and attr != "__init__":
                        continue
                    if callable(member) or isinstance(member, property):
                        yield f"{module.__name__}.{name}.{attr}", member


def test_every_public_name_has_a_docstring_and_typed_parameters():
    import enum
    import inspect
    untyped, undocumented = [], []
    for name, obj in _public_callables():
        target = obj.fget if isinstance(obj, property) else obj
        doc = inspect.getdoc(target) or ""
        if name.endswith("__init__") and not doc:
            continue  # the class carries the docstring
        if not doc.strip():
            undocumented.append(name)
        first = doc.split("\n")[0]
        if "handle" in first or ": object" in first or "-> object" in first:
            untyped.append(name)  # a pybind11 signature with an untyped argument
        if inspect.isclass(target) and issubclass(target, enum.Enum):
            continue  # called as the enum machinery's (value), not ours
        try:
            sig = inspect.signature(target)
        except (TypeError, ValueError):
            continue  # a native function: its docstring's signature was checked above
        for p in sig.parameters.values():
            if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            if p.annotation is inspect.Parameter.empty:
                untyped.append(f"{name}({p.name})")
    assert not undocumented, "no docstring: " + ", ".join(undocumented)
    assert not untyped, "untyped: " + ", ".join(untyped)


def test_find_path_equals_the_cli_and_multi_goal_takes_the_minimum(world):
    sim, e = world["sim"], world["episodes"][1]
    pf = sim.pathfinder
    a, b = e["start_position"], e["goals"][0]["position"]
    cli = run_agnav("nav", "path", "--dataset", str(world["dir"] / "ds"), "--scene", sim.scene_id,
                    "--from", ",".join(map(repr, a)), "--to", ",".join(map(repr, b)))
    path = agnav.ShortestPath()
    path.requested_start, path.requested_end = np.array(a, np.float32), np.array(b, np.float32)
    assert pf.find_path(path)
    assert path.geodesic_distance == pytest.approx(cli["distance_m"], abs=1e-5)
    assert len(path.points) == len(cli["path"])
    assert all(p.dtype == np.float32 and p.shape == (3,) for p in path.points)
    assert np.allclose(np.array(path.points), np.array(cli["path"]), atol=1e-5)
    # Several goals: the nearest one's distance.
    others = [w["goals"][0]["position"] for w in world["episodes"]]
    multi = agnav.MultiGoalShortestPath()
    multi.requested_start = np.array(a, np.float32)
    multi.requested_ends = [np.array(g, np.float32) for g in others]
    assert pf.find_path(multi)
    singles = [pf.geodesic_distance(a, g) for g in others]
    assert multi.geodesic_distance == pytest.approx(min(singles), abs=1e-5)
    assert pf.geodesic_distance(a, others) == pytest.approx(min(singles), abs=1e-5)
    # No path: False and inf, as habitat-sim.
    far = agnav.ShortestPath()
    far.requested_start, far.requested_end = np.array(a, np.float32), np.array([a[0] + 1000, a[1], a[2]], np.float32)
    assert not pf.find_path(far) and math.isinf(far.geodesic_distance) and far.points == []


def test_random_points_are_navigable_and_reproducible_under_seed(world):
    pf = world["sim"].pathfinder
    pf.seed(42)
    first = [pf.get_random_navigable_point() for _ in range(5)]
    pf.seed(42)
    again = [pf.get_random_navigable_point() for _ in range(5)]
    assert all(np.array_equal(x, y) for x, y in zip(first, again))
    assert all(pf.is_navigable(p) for p in first)
    assert len({tuple(p) for p in first}) == 5
    island = pf.get_island(first[0])
    on = pf.get_random_navigable_point(island_index=island)
    assert pf.get_island(on) == island
    assert np.isnan(pf.get_random_navigable_point(island_index=pf.num_islands + 3)).all()
    assert pf.is_loaded and pf.num_islands >= 1
    assert 0 < pf.island_area(island) <= pf.navigable_area
    lo, hi = pf.get_bounds()
    assert lo.dtype == np.float32 and (lo < hi).all()
    view = pf.get_topdown_view(0.25, float(first[0][1]))
    assert view.dtype == np.bool_ and view.any() and not view.all()
    assert np.array_equal(pf.snap_point(first[0], island_index=island), pf.snap_point(first[0]))


def test_try_step_into_a_wall_slides_as_habitats(world):
    """try_step is the agent's own step filter (the C++ motion's, checked in closed
    form by the nav tests); without sliding a step stays on its own line."""
    sim, pf = world["sim"], world["sim"].pathfinder
    e = world["episodes"][0]
    start = pf.snap_point(e["start_position"])
    hit = pf.closest_obstacle_surface_point(start, 5.0)
    assert hit.hit_dist == pytest.approx(pf.distance_to_closest_obstacle(start, 5.0))
    collided = 0
    for k in range(16):
        yaw = k * math.pi / 8
        forward = np.array([-math.sin(yaw), 0, -math.cos(yaw)], np.float32)
        here = start.copy()
        sim.set_agent_state(here, yaw=yaw)
        for _ in range(int(hit.hit_dist / 0.25) + 3):  # far enough to reach the wall
            step = sim.move_to(0.0, 0.25)
            want = np.array(step["path"][0], np.float32)
            end = here + 0.25 * forward
            assert np.allclose(pf.try_step(here, end), want, atol=1e-5), (k, here, end)
            flat = pf.try_step_no_sliding(here, end)
            # On the step's line in the ground plane: the cross product's y part.
            assert abs(float(np.cross(flat - here, forward)[1])) < 1e-3
            assert np.dot(flat - here, forward) <= 0.25 + 1e-5
            collided += step["collisions"]
            here = want
    assert collided > 0

def test_agent_state_is_habitat_labs(world):
    sim = world["sim"]
    sim.set_agent_state(world["episodes"][0]["start_position"], yaw=0.2)
    state = sim.get_agent_state()
    assert isinstance(state, agnav.AgentState) and state.position.dtype == np.float32
    sim.set_agent_state(state.position, state.rotation)
    sim.set_agent_state(*state)
    class Quat:
        x, y, z, w = 0.0, math.sin(0.3), 0.0, math.cos(0.3)
    sim.set_agent_state(state.position, Quat())
    assert sim.get_agent_state().yaw == pytest.approx(0.6, abs=1e-6)


# --- agnav.vlnce.Env: VLN-CE's task as habitat-lab runs it ---

def test_env_replays_gt_actions_with_rescores_metrics(world, tmp_path):
    env = agnav.vlnce.Env(str(world["dir"] / "ds"), "val")
    assert len(env.episodes) == len(world["episodes"])
    predictions, mine = {}, {}
    by_id = {str(e["episode_id"]): e for e in world["episodes"]}
    for _ in env.episodes:
        obs = env.reset()
        ep = env.current_episode
        assert isinstance(ep.episode_id, str) and ep.instruction.instruction_text
        assert obs["rgb"].shape == (224, 224, 3) and obs["depth"].shape == (256, 256, 1)
        assert obs["depth"].dtype == np.float32 and 0 <= obs["depth"].min() and obs["depth"].max() <= 1
        for action in by_id[ep.episode_id]["gt"]["actions"]:
            if env.episode_over:
                break
            obs = env.step(action)
        if not env.episode_over:
            env.step("STOP")
        assert env.episode_over
        with pytest.raises(RuntimeError, match="reset"):
            env.step(1)
        mine[ep.episode_id] = env.get_metrics()
        predictions[ep.episode_id] = env.trajectory()
        assert mine[ep.episode_id]["success"] == 1.0  # the gt actions reach the goal
    (tmp_path / "pred.json").write_text(json.dumps(predictions))
    run_agnav("import", "trajectories", str(tmp_path / "pred.json"), "--dataset",
              str(world["dir"] / "ds"), "--episodes", "val", "--run-dir", str(tmp_path / "run"))
    rescored = run_agnav("rescore", str(tmp_path / "run"))["episodes"]
    for eid, m in mine.items():
        for key in ("distance_to_goal", "success", "spl", "ndtw", "sdtw", "path_length",
                    "oracle_success", "steps_taken"):
            assert m[key] == pytest.approx(rescored[eid][key], abs=1e-6), (eid, key)


def test_env_actions_limits_and_waypoints(world):
    env = agnav.vlnce.Env(world["ds"], "val", config={"max_episode_steps": 5,
                                                      "depth": {"normalize_depth": False}})
    obs = env.reset()
    assert obs["depth"].max() > 1.0  # metres when not normalised
    for a in ("TURN_LEFT", 3, {"action": "TURN_LEFT"}, agnav.vlnce.MOVE_FORWARD):
        env.step(a)
    assert not env.episode_over
    env.step("TURN_RIGHT")
    assert env.episode_over and env.get_metrics()["steps_taken"] == 5  # VLN-CE's step limit
    env = agnav.vlnce.Env(world["ds"], "val")
    env.reset()
    env.step({"action": "move_to", "theta": math.radians(30), "rho": 0.75})
    m = env.get_metrics()
    assert m["steps_taken"] == 2 + 3  # two 15 degree turns, three steps
    assert len(env.trajectory()) == 1 + 5
    with pytest.raises(ValueError, match="action"):
        env.step(7)
    with pytest.raises(ValueError, match="unknown config key"):
        agnav.vlnce.Env(world["ds"], "val", config={"max_steps": 3})


def test_the_vlnce_eval_example_prints_rescores_aggregate(world, tmp_path):
    example = os.path.join(SOURCE, "examples", "vlnce_eval.py")
    results = {}
    for agent in ("gt", "random"):
        out = subprocess.run([sys.executable, example, str(world["dir"] / "ds"), "--split", "val",
                              "--agent", agent, "--out", str(tmp_path / f"{agent}.json")],
                             capture_output=True, text=True, env=os.environ)
        assert out.returncode == 0, out.stderr
        results[agent] = json.loads(out.stdout.strip().splitlines()[-1])
        assert "  SR " in out.stdout
    assert results["gt"]["aggregate"]["success"] == 1.0
    # The follower's aggregate is agnav rescore's of the same trajectories.
    run_agnav("import", "trajectories", str(tmp_path / "gt.json"), "--dataset",
              str(world["dir"] / "ds"), "--episodes", "val", "--run-dir", str(tmp_path / "run"))
    rescored = run_agnav("rescore", str(tmp_path / "run"))["aggregate"]
    for key in ("success", "spl", "ndtw", "distance_to_goal", "path_length"):
        assert results["gt"]["aggregate"][key] == pytest.approx(rescored[key], abs=1e-6), key
