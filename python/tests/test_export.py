"""D and E out, as arrays, .npz and robomimic-style HDF5."""

import json

import numpy as np
import pytest

import c2f


@pytest.fixture(scope="module")
def d(cache):
    return c2f.export.load("mug", "d", cache=cache, trajectories=8)


def test_arrays_have_the_documented_shapes_and_units(d):
    n = len(d["trajectory"])
    assert n > 100
    assert d["images"].shape == (n, 64, 64, 3) and d["images"].dtype == np.uint8
    assert d["labels"].shape == (n, 4) and d["tcp"].shape == (n, 4)
    assert d["meta"]["trajectories"] == 8 and d["meta"]["kind"] == "D"
    # Heights above the bottleneck are >= 0 and below the start height; yaw in (-pi, pi].
    assert (d["labels"][:, 3] >= -1e-9).all() and (d["labels"][:, 3] < 0.5).all()
    assert (np.abs(d["labels"][:, 2]) <= np.pi + 1e-9).all()
    assert set(np.unique(d["trajectory"])) == set(range(8))


def test_labels_and_tcp_give_back_the_training_bottleneck(d):
    # Every sample of D sees the object at its training pose: T_RE · T_EB is the same T_RB.
    env = c2f.envs.C2FEnv("mug")
    tb = env._env.info()["training_bottleneck"]
    for i in range(0, len(d["trajectory"]), 97):
        x, y, yaw = c2f.bench.to_robot(tuple(d["tcp"][i]), tuple(d["labels"][i, :3]))
        assert abs(x - tb[0]) < 1e-6 and abs(y - tb[1]) < 1e-6, (i, x, y, tb)
        assert abs(np.angle(np.exp(1j * (yaw - tb[3])))) < 1e-6


def test_npz_round_trip(d, tmp_path):
    p = tmp_path / "D.npz"
    c2f.export.to_npz(d, str(p))
    z = np.load(p)
    np.testing.assert_array_equal(z["images"], d["images"])
    np.testing.assert_array_equal(z["labels"], d["labels"])
    assert json.loads(str(z["meta"]))["key"] == d["meta"]["key"]
    assert not list(tmp_path.glob(".*.tmp"))


def test_hdf5_is_robomimic_shaped(d, tmp_path):
    h5py = pytest.importorskip("h5py")
    p = tmp_path / "D.hdf5"
    c2f.export.to_hdf5(d, str(p))
    with h5py.File(p) as f:
        demos = sorted(f["data"].keys())
        assert len(demos) == 8 and f["data"].attrs["total"] == len(d["trajectory"])
        first = f["data/demo_0"]
        assert first["obs/wrist_image"].shape[1:] == (64, 64, 3)
        assert first["labels"].shape[1] == 4
        assert json.loads(f["data"].attrs["env_args"])["env_name"] == "mug"


def test_the_export_command(cache, tmp_path, capsys):
    out = tmp_path / "E.npz"
    assert c2f.export.main(["mug", "--kind", "e", "--out", str(out), "--cache", cache, "--trajectories", "8"]) == 0
    assert np.load(out)["images"].shape[1:] == (64, 64, 3)
    assert c2f.export.main(["nothing", "--out", str(out), "--cache", cache]) == 1
    assert "knife" in capsys.readouterr().err


def test_episode_records_as_columns(cache, tmp_path):
    run = c2f.bench.reaching(["oracle", "visual-servoing"], objects=["mug"], quick=True, cache=cache,
                             out=str(tmp_path))
    cols = c2f.export.episodes(run)
    n = len(run["episodes"])
    assert cols["pos_mm"].shape == (n,) and cols["object_pose"].shape == (n, 3)
    assert set(cols["method"]) == {"Oracle", "Visual Servoing"}
    c2f.export.episodes_to_npz(str(tmp_path / "reaching.json"), str(tmp_path / "episodes.npz"))
    z = np.load(tmp_path / "episodes.npz")
    np.testing.assert_array_equal(z["pos_mm"], cols["pos_mm"])
