import subprocess
import sys

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.report.animation import Animator, animate, robot_of, vehicle_geometry


@pytest.fixture(scope="module")
def short_run():
    return run_scenario(scenarios.load("paper-tracking").model_copy(update={"duration": 3.0}))


def test_gif_and_mp4_have_the_expected_frames_and_size(short_run, tmp_path):
    from PIL import Image
    import imageio_ffmpeg

    n = animate(short_run, tmp_path / "a.gif", fps=10, speed=1.0, size=(4.0, 3.0), dpi=100)
    assert n == 31  # 0, 0.1, ..., 3.0 s
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.n_frames == 31 and gif.size == (400, 300)
    n = animate(short_run, tmp_path / "a.mp4", fps=10, speed=0.5, start=1.0, end=2.0, size=(4.0, 3.0), dpi=100)
    assert n == 21  # slowed: 1 simulated second over 2 s of video
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "a.mp4"))
    meta = next(imageio_ffmpeg.read_frames(str(tmp_path / "a.mp4")))
    assert frames == 21 and tuple(meta["size"]) == (400, 300)


def test_a_frame_shows_the_vehicle_where_the_result_says(short_run):
    anim = Animator(short_run, camera="fixed")
    try:
        spots = []
        for t in (0.5, 2.9):
            k = anim.sample_at(t)
            col, row = anim.project(k, short_run.xi[k, :3])
            img = anim.frame(k).astype(int)
            r, c = int(round(row)), int(round(col))
            patch = img[r - 2: r + 3, c - 2: c + 3]
            assert patch.max(axis=2).min() < 60, f"no dark body marker at {(c, r)} for t = {t}"
            spots.append((c, r))
        assert np.hypot(*np.subtract(spots[0], spots[1])) > 5  # the vehicle moved on screen
    finally:
        anim.close()


def test_drawn_arm_tip_is_the_logged_tool_position(short_run):
    robot = robot_of(short_run)
    for k in (0, 1500, 3000):
        geo = vehicle_geometry(robot, short_run.xi[k], short_run.alpha[k], short_run.xi_e[k])
        np.testing.assert_allclose(geo.joints[-1], short_run.xi_e[k, :3], atol=1e-12)


def test_animate_command(short_run, tmp_path):
    short_run.save_parquet(tmp_path / "r.parquet")
    ok = subprocess.run([sys.executable, "-m", "tiltquad", "animate", str(tmp_path / "r.parquet"), "--out",
                         str(tmp_path / "r.gif"), "--fps", "5", "--end", "1.0"], capture_output=True, text=True)
    assert ok.returncode == 0 and "6 frames" in ok.stdout, ok.stderr
    bad = subprocess.run([sys.executable, "-m", "tiltquad", "animate", str(tmp_path / "r.parquet"), "--out",
                          str(tmp_path / "r.avi")], capture_output=True, text=True)
    assert bad.returncode == 2 and "must end in .gif or .mp4" in bad.stderr


def test_frames_are_800_by_600_with_a_legend_entry_for_every_drawn_element(short_run):
    from tiltquad.report.animation import ELEMENTS

    anim = Animator(short_run)
    try:
        frame = anim.frame(anim.sample_at(1.0))
        assert frame.shape == (600, 800, 3)
        legend = [t.get_text() for t in anim.fig.legends[0].get_texts()]
        assert legend == [label for label, _ in ELEMENTS.values()]
        # the reference path is cut at the followed box: mplot3d would draw it outside the axes
        lo, hi = anim._box
        xs, ys, zs = anim.reference.get_data_3d()
        pts = np.column_stack([xs, ys, zs])
        inside = pts[np.all(np.isfinite(pts), axis=1)]
        assert len(inside) and np.all((inside >= lo - 1e-12) & (inside <= hi + 1e-12))
    finally:
        anim.close()
