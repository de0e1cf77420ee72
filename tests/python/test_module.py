"""The Python module: images are the program's, scenes come as paths, Scene objects, dicts or
lists, errors raise ValueError or OSError with the program's lines. ctest runs this with
PYTHONPATH at the built module, ELL_BINARY the program and ELL_SOURCE_DIR the sources."""
import json
import os
import subprocess
import threading

import numpy as np
import pytest
from OpenImageIO import ImageBuf

import ellipsoids

SRC = os.environ["ELL_SOURCE_DIR"]
BINARY = os.environ["ELL_BINARY"]
CANONICAL = os.path.join(SRC, "scenes", "ellipsoids.json")
RANDOM = os.path.join(SRC, "scenes", "random1000.json")


def program(*args):
    return subprocess.run([BINARY, *args], capture_output=True, text=True)


def program_image(tmp_path, scene, *args, name="cli.png"):
    # A fresh name each time: ImageBuf caches what it read by file name.
    name = f"{len(list(tmp_path.iterdir()))}-{name}"
    out = str(tmp_path / name)
    result = program("render", scene, "-q", "-o", out, *args)
    assert result.returncode == 0, result.stderr
    return ImageBuf(out).get_pixels(format="uint8" if name.endswith(".png") else "float")


def paths():
    info = program("info", CANONICAL).stdout
    line = next(l for l in info.splitlines() if l.startswith("simd targets supported here:"))
    targets = line.split(":", 1)[1].split("(")[0].replace(",", " ").split()
    return targets + ["scalar", "scalar-float"]


@pytest.mark.parametrize("mode", ["lit", "unlit"])
def test_images_are_the_programs_on_every_path(tmp_path, mode):
    for simd in paths():
        expected = program_image(tmp_path, RANDOM, "--width", "97", "--height", "131",
                                 "--simd", simd, "--mode", mode)
        image = ellipsoids.render(RANDOM, width=97, height=131, mode=mode, simd=simd)
        assert image.shape == (131, 97, 3) and image.dtype == np.uint8
        assert np.array_equal(image, expected), simd


def test_float_and_alpha(tmp_path):
    expected = program_image(tmp_path, CANONICAL, "--alpha", name="cli.exr")
    image = ellipsoids.render(CANONICAL, alpha=True, dtype="float32")
    assert image.shape == (512, 512, 4) and image.dtype == np.float32
    assert np.array_equal(image, expected)


def test_scenes_as_dicts_lists_and_scene_objects():
    with open(CANONICAL) as f:
        listed = json.load(f)
    expected = ellipsoids.render(CANONICAL)
    assert np.array_equal(ellipsoids.render(listed), expected)
    assert np.array_equal(ellipsoids.render({"ellipsoids": listed}), expected)
    scene = ellipsoids.Scene(CANONICAL)
    assert len(scene) == 3 and scene.source == CANONICAL
    assert np.array_equal(ellipsoids.render(scene), expected)
    # numpy values in a dict are their Python numbers.
    listed[0]["x"] = np.float64(listed[0]["x"])
    listed[0]["ambient"] = np.array(listed[0]["ambient"])
    assert np.array_equal(ellipsoids.render(listed), expected)
    # Moving the camera.
    scene.camera = {"eye": [0.5, 0.5, -1.0]}
    assert scene.camera["eye"] == [0.5, 0.5, -1.0]
    assert not np.array_equal(ellipsoids.render(scene), expected)


def test_out_reuses_the_callers_array():
    out = np.zeros((64, 80, 3), np.uint8)
    image = ellipsoids.render(CANONICAL, width=80, height=64, out=out)
    assert image is out or np.shares_memory(image, out)
    assert np.array_equal(out, ellipsoids.render(CANONICAL, width=80, height=64))
    with pytest.raises(ValueError, match="out must be"):
        ellipsoids.render(CANONICAL, width=81, height=64, out=out)


def test_file_output_is_the_programs(tmp_path):
    stats = ellipsoids.render_to_file(CANONICAL, tmp_path / "py.png")
    assert stats["width"] == 512 and stats["tests"] > 0
    assert program("render", CANONICAL, "-q", "-o", str(tmp_path / "cli.png")).returncode == 0
    assert (tmp_path / "py.png").read_bytes() == (tmp_path / "cli.png").read_bytes()


def test_errors_carry_the_programs_lines(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('[{"x": 1}]')
    line = program("render", str(bad), "-o", str(tmp_path / "x.png")).stderr.strip()
    with pytest.raises(ValueError) as e:
        ellipsoids.render(str(bad))
    assert str(e.value) == line
    with pytest.raises(ValueError, match=r"<dict>: ellipsoids\[0\]\.b: must be a positive"):
        ellipsoids.render({"ellipsoids": [{"x": 0, "y": 0, "z": 0, "a": 1, "b": -1, "c": 1,
                                           "ambient": [0, 0, 0], "diffuse": [0, 0, 0],
                                           "specular": [0, 0, 0], "n": 1}]})
    with pytest.raises(OSError, match="cannot read"):
        ellipsoids.render(tmp_path / "missing.json")
    with pytest.raises(OSError, match="does not exist"):
        ellipsoids.render_to_file(CANONICAL, tmp_path / "no" / "x.png")
    assert not (tmp_path / "no").exists()
    with pytest.raises(ValueError, match="mode"):
        ellipsoids.render(CANONICAL, mode="shiny")
    with pytest.raises(ValueError):
        ellipsoids.render(CANONICAL, simd="no-such-path")
    with pytest.raises(ValueError, match="dtype"):
        ellipsoids.render(CANONICAL, dtype="int16")


def test_stats_and_profile():
    image, stats = ellipsoids.render(RANDOM, width=256, height=192, profile=True, threads=1)
    assert image.shape == (192, 256, 3)
    assert stats["threads"] == 1 and stats["path"]
    tiles = stats["tiles"]
    assert len(tiles["ms"]) == stats["tile_count"]
    area = ((tiles["x1"] - tiles["x0"]) * (tiles["y1"] - tiles["y0"])).sum()
    assert area == 256 * 192


def test_progress_runs_with_the_gil_released():
    # The callback runs on the renderer's reporter thread, which takes the GIL: were the
    # GIL held through the render, the frame's end (which waits for that thread) would hang.
    calls = []
    ellipsoids.render(CANONICAL, progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1] == (512, 512)
    # Another Python thread runs meanwhile.
    results = []
    worker = threading.Thread(target=lambda: results.append(ellipsoids.render(CANONICAL)))
    worker.start()
    ellipsoids.render(RANDOM)
    worker.join()
    assert np.array_equal(results[0], ellipsoids.render(CANONICAL))


def test_an_exception_in_progress_stops_the_frame():
    def fail(done, total):
        raise RuntimeError("stop here")
    with pytest.raises(RuntimeError, match="stop here"):
        ellipsoids.render(CANONICAL, width=4096, height=4096, progress=fail)


def test_camera_path_frames(tmp_path):
    scene = {"ellipsoids": json.load(open(CANONICAL)), "camera_path": [
        {"eye": [0.5, 0.5, -0.5]}, {"eye": [0.6, 0.4, -0.7]}]}
    first = ellipsoids.render(scene, frame=0, frames=3)
    assert np.array_equal(first, ellipsoids.render(CANONICAL))
    assert not np.array_equal(first, ellipsoids.render(scene, frame=2, frames=3))
    assert ellipsoids.Scene(scene).camera_at(2, 3)["eye"] == [0.6, 0.4, -0.7]
    with pytest.raises(ValueError):
        ellipsoids.render(scene, frame=3, frames=3)


def test_ctrl_c_stops_the_frame_and_writes_nothing(tmp_path):
    import signal

    def interrupt(done, total):
        os.kill(os.getpid(), signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        ellipsoids.render_to_file(CANONICAL, tmp_path / "big.png", width=16384, height=16384,
                                  progress=interrupt)
    assert list(tmp_path.iterdir()) == []
    # Python's own handler is back.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
