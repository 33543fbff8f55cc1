"""Your own estimator in the benches: same poses, networks and seeds as the paper's methods."""

import glob
import json
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import c2f
from estimators import NearestInD, Raises, ReturnsNaN, RunningMedian, WrongShape

HERE = os.path.dirname(__file__)
ROOT = os.path.dirname(os.path.dirname(HERE))
PAPER = ["oracle", "visual-servoing", "filtering-prior"]


@pytest.fixture(scope="module")
def run(cache, tmp_path_factory):
    d = c2f.export.load("mug", "d", cache=cache, trajectories=8)
    out = str(tmp_path_factory.mktemp("reaching"))
    r = c2f.bench.reaching(PAPER + [RunningMedian(), NearestInD(d)], objects=["mug"], quick=True, cache=cache, out=out)
    return r, out


def test_user_rows_and_verdicts_are_in_the_table(run):
    r, out = run
    names = {e["method"] for e in r["episodes"]}
    assert {"Running median", "Nearest image in D", "Visual Servoing"} <= names
    for e in r["episodes"]:
        assert np.isfinite(e["pos_mm"])
    md = open(os.path.join(out, "reaching.md")).read()
    assert "Running median" in md and "Nearest image in D" in md
    assert "Not the paper's: Running median beats Visual Servoing" in md
    assert "(from Python: c2f.bench.reaching)" in md  # the header names the command
    # The plain binary renders it again (its rows are keyed by name, the episodes recomputed).
    binary = os.environ.get("C2F_BIN") or os.path.join(ROOT, "target", "release", "c2f")
    again = subprocess.run([binary, "report", os.path.join(out, "reaching.json"),
                            "--out", os.path.join(out, "again")], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert "Not the paper's: Running median beats" in open(os.path.join(out, "again", "reaching.md")).read()


def test_user_episodes_run_on_the_bench_poses(run):
    r, _ = run
    by = {}
    for e in r["episodes"]:
        by.setdefault(e["pose"], set()).add(tuple(e["object_pose"]))
    assert all(len(v) == 1 for v in by.values()), by  # every method saw the same poses
    env = gym.make("c2f/Mug-v0")
    for e in r["episodes"]:
        _, info = env.reset(seed=r["provenance"]["seed"], options={"pose": e["pose"]})
        np.testing.assert_allclose(info["object_pose"], e["object_pose"], rtol=0, atol=1e-12)


def test_a_rerun_reuses_every_cached_episode_and_an_edit_reruns_only_its_own(run, cache, tmp_path):
    again = c2f.bench.reaching(PAPER + [RunningMedian()], objects=["mug"], quick=True, cache=cache, out=str(tmp_path))
    assert again["provenance"]["units_built"] == 0, again["provenance"]
    # Another state is another version of the method: its 2 episodes run, nothing else (the
    # salt keeps the state new when the cache is kept between test runs).
    edited_estimator = RunningMedian(k=3)
    edited_estimator.salt = os.urandom(8).hex()
    edited = c2f.bench.reaching(PAPER + [edited_estimator], objects=["mug"], quick=True, cache=cache,
                                out=str(tmp_path))
    assert edited["provenance"]["units_built"] == 2, edited["provenance"]


@pytest.mark.parametrize(
    "bad, message",
    [(Raises(), "my network is not trained yet"), (ReturnsNaN(), "finite"), (WrongShape(), "3 numbers")],
)
def test_a_bad_estimator_is_named_and_nothing_of_it_is_cached(bad, message, cache, tmp_path, capfd):
    with pytest.raises(RuntimeError, match="failed"):
        c2f.bench.reaching(["visual-servoing", bad], objects=["mug"], quick=True, cache=cache, out=str(tmp_path))
    err = capfd.readouterr().err
    assert bad.name in err and message in err, err[-2000:]
    slug = "py-" + bad.name.lower().replace(" ", "-")
    assert not glob.glob(os.path.join(cache, "episodes", "**", f"{slug}-*"), recursive=True)


def test_registering_a_builtin_name_is_refused():
    class Clash(RunningMedian):
        name = "Visual Servoing"

    with pytest.raises(ValueError, match="built-in"):
        c2f.bench.register(Clash())
    with pytest.raises(TypeError, match="no reset"):
        c2f.bench.register(object())


def test_the_command_line_takes_py_module_attr(cache, tmp_path):
    env = dict(os.environ, PYTHONPATH=HERE + os.pathsep + os.environ.get("PYTHONPATH", ""))
    args = ["bench", "reaching", "--objects", "mug", "--quick", "--cache", cache, "--out", str(tmp_path),
            "--methods", "visual-servoing,py:estimators:running_median"]
    r = subprocess.run([sys.executable, "-m", "c2f"] + args, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = {e["method"] for e in json.load(open(tmp_path / "reaching.json"))["episodes"]}
    assert rows == {"Visual Servoing", "Running median"}
    bad = subprocess.run([sys.executable, "-m", "c2f"] + args[:-1] + ["py:estimators:nothing_here"], env=env,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and "nothing_here" in bad.stderr


def test_imitation_with_a_user_estimator(cache, tmp_path):
    r = c2f.bench.imitation(["vs", RunningMedian()], tasks=["lid"], quick=True, cache=cache, out=str(tmp_path))
    rows = {e["method"] for e in r["episodes"]}
    assert rows == {"Visual Servoing", "Running median", "Running median + Correction"}, rows
    # The task envs reset to the imitation bench's poses too.
    env = gym.make("c2f/Lid-v0")
    for e in r["episodes"]:
        _, info = env.reset(seed=r["provenance"]["seed"], options={"pose": e["pose"]})
        np.testing.assert_allclose(info["object_pose"], e["object"], rtol=0, atol=1e-12)


def test_shards_and_merge_carry_a_python_estimator(cache, tmp_path):
    env = dict(os.environ, PYTHONPATH=HERE + os.pathsep + os.environ.get("PYTHONPATH", ""))
    base = ["--objects", "mug", "--quick", "--cache", cache, "--out", str(tmp_path), "--seed", "5",
            "--methods", "visual-servoing,py:estimators:running_median"]
    for shard in ["1/2", "2/2"]:
        r = subprocess.run([sys.executable, "-m", "c2f", "bench", "reaching", "--shard", shard] + base, env=env,
                           capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, r.stderr[-3000:]
    r = subprocess.run([sys.executable, "-m", "c2f", "merge", "reaching"] + base, env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = {e["method"] for e in json.load(open(tmp_path / "reaching.json"))["episodes"]}
    assert rows == {"Visual Servoing", "Running median"}


def test_ctrl_c_stops_a_bench_run_from_python(tmp_path):
    import signal
    import time

    # Three interrupts at different moments of the run: ending the process while its threads still
    # render once corrupted the heap in about half of them (SIGSEGV/SIGABRT, not 130).
    for i, delay in enumerate([0.0, 0.1, 0.3]):
        out = tmp_path / f"run{i}"
        code = ("import c2f; c2f.bench.reaching(['oracle'], objects=['kettle'], quick=True, "
                f"cache={str(out / 'cache')!r}, out={str(out)!r})")
        # A shell that starts a job in the background without job control (`cmd &` in a script, as
        # CI runners and nohup'd jobs do) leaves SIGINT ignored for it and its children, and Python
        # then installs no handler: give the child the default disposition, as a terminal's would.
        p = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        # Interrupt once the bench has begun (its first progress line), not after a fixed sleep:
        # the quick run can finish within 3 s on a fast machine, and then nothing is left to stop.
        first = p.stderr.readline()
        assert "dataset D" in first, first
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert p.returncode == 130, (delay, err[-2000:])
        assert "interrupted" in err
        assert not (out / "reaching.md").exists()
