"""Fixtures of the Python module's tests: the agnav binary, and one synthetic
world (a scene, five episodes with gt) made with it and shared by every test
file."""
import json
import os
import subprocess

import pytest

import agnav

AGNAV = os.environ.get("AGNAV_BINARY", "agnav")
SOURCE = os.environ.get("AGNAV_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


def run_agnav(*args):
    out = subprocess.run([AGNAV, "--json", *args], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.fixture(scope="session")
def world(tmp_path_factory):
    d = tmp_path_factory.mktemp("agnav")
    run_agnav("synth", "--out", str(d / "synth"), "--scenes", "1", "--episodes", "5", "--seed", "7",
              "--dataset", str(d / "ds"))
    ds = agnav.Dataset(str(d / "ds"))
    episodes = ds.episodes("val")
    sim = agnav.Simulator(ds, episodes[0]["scene_id"], views=4, width=96, height=72, hfov_deg=90)
    return {"dir": d, "ds": ds, "episodes": episodes, "sim": sim}


