"""Animations of a plan and of a run folder: frames against the model, GIF/MP4 files, the CLI.

The plan is paper-line on a small budget (11 points × 20 generations: the frames, not the
optimum, are under test). Each drawn link is compared with the kinematics of the simulation at
the frame's instant: link 2 = ``flexgps.physics.kinematics.link_points`` with w(x, t) = φ̂(x)·η(t)
(the mode shapes of :func:`flexgps.physics.beam.shapes_np`), both in float64 through the same
formula, so they agree to rounding.
"""

from __future__ import annotations

import math
import os

import matplotlib
import matplotlib.animation
import numpy as np
import pytest
from PIL import Image

import flexgps
from flexgps import cli, plotting
from flexgps.physics import kinematics
from flexgps.physics.beam import shapes_np
from flexgps.plotting import _animation, _motion

SMALL = {"generations": 20, "points": 11}
RUN = ["--generations", "20", "--points", "11", "--no-cache", "-q"]
#: Every CLI call here: no persistent compilation cache (it would be switched on for the whole
#: test process), no progress lines.
QUIET = ["--no-cache", "-q"]


@pytest.fixture(scope="module")
def small():
    plan = flexgps.plan("paper-line", seed=0, **SMALL)
    return plan, flexgps.simulate(plan)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "paper-line"
    assert cli.main(["run", "paper-line", "--out", str(out), "--no-figures", *RUN]) == 0
    return out


def _w(plan, sim, x):
    """(T, Nx) w(x, t) = φ̂(x)·η(t), m: the model's link-2 shape on the simulation's grid."""
    return np.asarray(sim.eta) @ shapes_np(plan.scenario.arm.modal_basis(), x).T


def test_frames_draw_the_bent_link_of_the_model(small):
    plan, sim = small
    anim = plotting.animate(plan, simulation=sim, speed=4.0, fps=2.0, exaggeration=5.0, dpi=40)
    span = float(sim.t[-1] - sim.t[0])  # 10 s of motion + 2 s settle
    assert anim.count == math.floor(span * 2.0 / 4.0) + 1 == 7
    grid = float(sim.t[1] - sim.t[0])
    np.testing.assert_allclose(anim.times, sim.t[0] + 2.0 * np.arange(7))
    assert np.all(np.abs(sim.t[anim.indices] - anim.times) <= grid / 2 + 1e-12)
    x = anim.motion.x
    assert x[0] == 0.0 and x[-1] == plan.scenario.arm.L2
    w = _w(plan, sim, x)
    L1 = plan.scenario.arm.L1
    for j in (0, 2, 6):
        artists = anim.show_frame(j)
        k = int(anim.indices[j])
        expected = np.asarray(kinematics.link_points(sim.theta[k], x, 5.0 * w[k], L1))
        np.testing.assert_allclose(artists["link2"].get_xydata(), expected, rtol=0, atol=1e-12)
        elbow = np.asarray(kinematics.elbow_position(sim.theta[k], L1))
        np.testing.assert_allclose(artists["link1"].get_xydata(), [[0.0, 0.0], elbow], atol=1e-15)
        np.testing.assert_allclose(artists["tip"].get_xydata(), sim.tip[: k + 1], atol=0)
        assert artists["time"].get_text().startswith(f"t = {sim.t[k]:.2f} s")
        assert ("joints held" in artists["time"].get_text()) == (sim.t[k] > plan.t[-1] + 1e-9)
    assert "deflection ×5" in anim.artists["link2"].axes.get_title()
    # Rendered inline (JavaScript HTML), and so never "deleted without rendering anything".
    html = anim._repr_html_()
    assert "<img id=" in html and html.count("data:image/png;base64") == anim.count


def test_unexaggerated_tip_is_the_simulated_tip(small):
    plan, sim = small
    anim = plotting.animate(plan, simulation=sim, speed=6.0, fps=1.0, dpi=30)
    for j in range(anim.count):
        k = int(anim.indices[j])
        # The link's end at x = L2 is the simulator's own tip (same kinematics, w at L2 = w_tip).
        np.testing.assert_allclose(anim.arms[j, -1], sim.tip[k], atol=1e-12)
    assert "deflection" not in anim.artists["link2"].axes.get_title()
    anim.to_jshtml()


def test_gif_frame_count_size_and_atomic_write(small, tmp_path):
    plan, sim = small
    path = plotting.save_animation(
        plan, tmp_path / "sub" / "a.gif", simulation=sim, speed=4.0, fps=2.0, dpi=40, size=4.0
    )
    assert path == tmp_path / "sub" / "a.gif"
    assert os.listdir(path.parent) == ["a.gif"]  # no temporary file left behind
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 7 and im.size == (160, 160)
        assert im.info["duration"] == 500 and im.info["loop"] == 0
        im.seek(6)
        last = np.asarray(im.convert("RGB"))
    assert last.std() > 0  # something is drawn
    before = path.read_bytes()

    def broken(frames, fh):
        fh.write(b"partial")
        raise RuntimeError("boom")

    original = _animation._write_gif
    _animation._write_gif = broken
    try:
        with pytest.raises(RuntimeError, match="boom"):
            plotting.save_animation(plan, path, simulation=sim, speed=4.0, fps=2.0, dpi=40)
    finally:
        _animation._write_gif = original
    assert path.read_bytes() == before and os.listdir(path.parent) == ["a.gif"]


def test_mp4_with_ffmpeg(small, tmp_path, monkeypatch):
    # The dev extra's imageio-ffmpeg ships an ffmpeg binary: Matplotlib's writer is pointed at it.
    import imageio_ffmpeg

    monkeypatch.setitem(
        matplotlib.rcParams, "animation.ffmpeg_path", imageio_ffmpeg.get_ffmpeg_exe()
    )
    assert matplotlib.animation.writers.is_available("ffmpeg")
    plan, sim = small
    path = plotting.save_animation(plan, tmp_path / "a.mp4", simulation=sim, speed=4.0, fps=2.0)
    data = path.read_bytes()
    assert data[4:8] == b"ftyp" and os.listdir(tmp_path) == ["a.mp4"]  # an MP4 container


def test_bad_options_are_one_line_errors(small, tmp_path, monkeypatch):
    plan, sim = small
    cases = [
        ({"speed": 0.0}, "speed must be a positive"),
        ({"fps": math.nan}, "fps must be a positive"),
        ({"exaggeration": -1.0}, "exaggeration must be"),
        ({"speed": 1e-3, "fps": 10.0}, "closer than the simulation's step"),
        ({"speed": 0.0022, "fps": 1.0}, "5455 frames .* at most 5000"),
    ]
    for kwargs, match in cases:
        with pytest.raises(ValueError, match=match):
            plotting.animate(plan, simulation=sim, **kwargs)
    with pytest.raises(ValueError, match=r"suffix must be \.gif or \.mp4"):
        plotting.save_animation(plan, tmp_path / "a.png", simulation=sim)
    monkeypatch.setattr(matplotlib.animation.writers, "is_available", lambda name: False)
    with pytest.raises(ValueError, match="MP4 needs ffmpeg"):
        plotting.save_animation(plan, tmp_path / "a.mp4", simulation=sim)
    with pytest.raises(TypeError, match="flexgps.Plan or a flexgps run folder"):
        plotting.animate(object())
    with pytest.raises(ValueError, match="no such folder"):
        plotting.animate(str(tmp_path / "missing"))
    assert os.listdir(tmp_path) == []


def test_run_folder_is_animated_without_replanning(small, run_folder, monkeypatch):
    plan, sim = small  # the same scenario, seed and budget as the folder's run
    from flexgps import planning

    def no_planning(*args, **kwargs):
        raise AssertionError("a run folder must not be re-planned")

    monkeypatch.setattr(planning, "plan", no_planning)
    folder = _motion.from_folder(run_folder)
    mine = _motion.from_plan(plan, sim)
    assert folder.name == "paper-line" and folder.t_end == plan.t[-1]
    # The folder's CSVs keep 12 significant digits.
    for name in ("t", "theta", "tip", "desired", "samples", "w"):
        np.testing.assert_allclose(
            getattr(folder, name), getattr(mine, name), rtol=1e-10, atol=1e-11, err_msg=name
        )
    anim = plotting.animate(str(run_folder), speed=6.0, fps=1.0, dpi=30)
    np.testing.assert_allclose(anim.arms[-1, -1], folder.tip[anim.indices[-1]], atol=1e-10)
    anim.to_jshtml()


def test_damaged_or_mismatched_folders(run_folder, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(run_folder, bad)
    (bad / "dynamics.csv").unlink()
    with pytest.raises(ValueError, match="not a flexgps run folder: it has no dynamics.csv"):
        _motion.from_folder(bad)
    shutil.copy(run_folder / "dynamics.csv", bad / "dynamics.csv")
    text = (bad / "trajectory.csv").read_text().splitlines()
    header, rows = text[0], text[1:]
    cols = header.split(",")
    j = cols.index("theta2")
    fields = rows[5].split(",")
    fields[j] = str(float(fields[j]) + 0.05)  # another plan's sample
    rows[5] = ",".join(fields)
    (bad / "trajectory.csv").write_text("\n".join([header, *rows]) + "\n")
    with pytest.raises(ValueError, match="do not belong together"):
        _motion.from_folder(bad)
    (bad / "trajectory.csv").write_text("t,theta1\n0,1\n")
    with pytest.raises(ValueError, match="no column theta2"):
        _motion.from_folder(bad)
    (bad / "result.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a JSON document"):
        _motion.from_folder(bad)


def test_cli_animate_and_run_animate(run_folder, tmp_path, capsys):
    argv = ["animate", str(run_folder), "--speed", "6", "--fps", "1", "--dpi", "30", *QUIET]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out.strip()
    assert out == str(run_folder / "animation.gif")
    with Image.open(out) as im:
        assert im.n_frames == 3 and im.size == (180, 180)
    gif = tmp_path / "line.gif"
    argv = ["animate", "paper-line", "--out", str(gif), "--speed", "6", "--fps", "1", *RUN]
    assert cli.main(argv) == 0
    assert capsys.readouterr().out.strip() == str(gif)
    run = tmp_path / "run"
    argv = ["run", "paper-line", "--out", str(run), "--no-figures", "--animate", "--speed", "6"]
    assert cli.main([*argv, *RUN]) == 0
    with Image.open(run / "animation.gif") as im:  # default fps 10: ⌊12 s · 10 / 6⌋ + 1
        assert im.n_frames == 21


@pytest.mark.parametrize(
    "argv, match",
    [
        (["animate", "paper-line", "--out", "x.png"], "suffix must be .gif or .mp4"),
        (["animate", "paper-line", "--speed", "0"], "--speed must be a positive"),
        (["animate", "paper-line", "--fps", "nan"], "--fps must be a positive"),
        (["animate", "no-such-case"], "unknown scenario 'no-such-case'"),
        (["animate", "three-link-line"], "draws the two-link arm only"),  # before planning
        (["run", "paper-line", "--speed", "2"], "--speed applies to the animation: add --animate"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(argv, match, capsys):
    assert cli.main([*argv, *QUIET]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err, err


def test_cli_refuses_planning_options_for_a_folder_and_mp4_without_ffmpeg(
    run_folder, capsys, monkeypatch
):
    assert cli.main(["animate", str(run_folder), "--generations", "5", *QUIET]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--generations: a run folder is animated as it was" in err
    monkeypatch.setattr(matplotlib.animation.writers, "is_available", lambda name: False)
    argv = ["animate", str(run_folder), "--out", str(run_folder / "a.mp4"), *QUIET]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "MP4 needs ffmpeg" in err
    assert not (run_folder / "a.mp4").exists()


def test_top_level_names():
    assert flexgps.animate is plotting.animate and flexgps.explore is plotting.explore


def test_plan_and_simulation_animate_methods(small):
    plan, sim = small
    anim = plan.animate(speed=4.0, fps=2.0, dpi=40)
    assert isinstance(anim, plotting.ArmAnimation)
    anim.to_jshtml()  # rendered (an unrendered animation warns when deleted)
    arm = plan.scenario.arm
    free = flexgps.simulate(arm, t=plan.t, theta=plan.theta, settle=0.5)  # no path
    motion = plotting.from_simulation(arm, free)
    x = np.linspace(0.0, arm.L2, _motion.STATIONS)
    np.testing.assert_allclose(motion.w, np.asarray(free.eta) @ shapes_np(arm.modal_basis(), x).T)
    np.testing.assert_array_equal(motion.desired, np.asarray(free.tip))  # the tip's own trace
    anim = free.animate(arm, speed=4.0, fps=2.0, dpi=40)
    assert isinstance(anim, plotting.ArmAnimation)
    anim.to_jshtml()
    with pytest.raises(ValueError, match="one flexgps.physics.Simulation"):
        plotting.from_simulation(arm, flexgps.simulate(arm, t=plan.t, theta=plan.theta[None]))
