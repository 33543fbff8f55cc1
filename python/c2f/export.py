"""Datasets D and E out of the harness, in the formats people train on.

``load(name, kind="d")`` returns D (f's training set) or E (g's) of a task or reaching object as
numpy arrays, collected exactly as the benches collect it (and cached, so a bench afterwards
reuses it):

- ``images``: (N, 64, 64, 3) uint8 wrist images;
- ``labels``: (N, 4) float64: the bottleneck in the (vertical) tcp frame, x and y in m and yaw
  in rad, and the tcp's height above the bottleneck in m (f's regression target is x, y, yaw);
- ``tcp``: (N, 4) float64: the tcp pose when the image was taken, x, y, z in m, yaw in rad,
  robot frame;
- ``trajectory``: (N,) int64: which trajectory of the collection the sample belongs to.

``to_npz`` writes them to one ``.npz``; ``to_hdf5`` to a robomimic-style HDF5 (``data/demo_K``
per trajectory, with ``obs/wrist_image``, ``obs/tcp_pose``, ``labels`` and ``env_args``).
``python -m c2f.export NAME --kind d --format npz|hdf5 --out FILE`` does the same from a shell.
``episodes(RUN.json)`` / ``episodes_to_npz`` turn a bench run's episode records into column
arrays (one row per episode).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

import numpy as np

from . import _native

FIELDS = {
    "labels": ["bottleneck_x_m", "bottleneck_y_m", "bottleneck_yaw_rad", "height_above_bottleneck_m"],
    "tcp": ["x_m", "y_m", "z_m", "yaw_rad"],
}


def load(name: str, kind: str = "d", *, seed: int = 0, cache: str | None = None, config: str | None = None,
         trajectories: int | None = None) -> dict:
    """D or E of ``name`` as arrays (see the module docstring); ``meta`` is the cache unit's key
    and inputs (the configuration, seed and code it came from)."""
    d = _native.dataset(name, kind, seed, cache, config, trajectories)
    d["meta"] = json.loads(d["meta"])
    d["fields"] = FIELDS
    d["name"] = name
    return d


def _atomic(path: str, write) -> None:
    folder = os.path.dirname(os.path.abspath(path)) or "."
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def to_npz(data: dict, path: str) -> None:
    """Writes ``data`` (from ``load``) to ``path`` (``.npz``), atomically."""

    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez_compressed(
                f,
                images=data["images"],
                labels=data["labels"],
                tcp=data["tcp"],
                trajectory=data["trajectory"],
                meta=np.array(json.dumps({"name": data["name"], "fields": FIELDS, **data["meta"]})),
            )

    _atomic(path, write)


def to_hdf5(data: dict, path: str) -> None:
    """Writes ``data`` to a robomimic-style HDF5 file, atomically: ``data/demo_K/obs/wrist_image``
    (T, 64, 64, 3), ``obs/tcp_pose`` (T, 4), ``labels`` (T, 4) per trajectory K, with
    ``data.attrs["env_args"]`` and ``total``. Needs h5py (``pip install h5py``)."""
    try:
        import h5py
    except ImportError as e:  # pragma: no cover - depends on the user's environment
        raise ImportError("to_hdf5 needs h5py: pip install h5py") from e

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            g = f.create_group("data")
            traj = data["trajectory"]
            for k, t in enumerate(np.unique(traj)):
                idx = np.flatnonzero(traj == t)
                demo = g.create_group(f"demo_{k}")
                demo.attrs["num_samples"] = len(idx)
                demo.attrs["trajectory"] = int(t)
                obs = demo.create_group("obs")
                obs.create_dataset("wrist_image", data=data["images"][idx], compression="gzip")
                obs.create_dataset("tcp_pose", data=data["tcp"][idx])
                demo.create_dataset("labels", data=data["labels"][idx])
            g.attrs["total"] = int(len(traj))
            g.attrs["env_args"] = json.dumps(
                {"env_name": data["name"], "type": "c2f", "env_kwargs": {}, "fields": FIELDS, **data["meta"]}
            )

    _atomic(path, write)


def episodes(run: str | dict) -> dict:
    """The episode records of a bench run (its ``.json`` path, or the dict ``c2f.bench`` returns)
    as column arrays: one row per episode, every numeric or string field of the records (e.g.
    Table I's ``pos_mm``, ``ori_deg``; Table II's ``success``, ``error_mm``), vectors as (N, k)
    arrays (``object_pose``, ``bottleneck``, ``final_tcp``/``start``), ``None`` as NaN."""
    if isinstance(run, (str, os.PathLike)):
        with open(run) as f:
            run = json.load(f)
    eps = run["episodes"]
    if not eps:
        raise ValueError("the run has no episodes")
    out = {}
    for key in eps[0]:
        vals = [e.get(key) for e in eps]
        first = next((v for v in vals if v is not None), None)
        if isinstance(first, bool):
            out[key] = np.array([bool(v) for v in vals])
        elif isinstance(first, (int, float)):
            out[key] = np.array([np.nan if v is None else v for v in vals], dtype=np.float64 if isinstance(first, float) else np.int64)
        elif isinstance(first, str) or first is None:
            out[key] = np.array(["" if v is None else str(v) for v in vals])
        elif isinstance(first, list) and all(isinstance(x, (int, float)) for x in first):
            width = len(first)
            out[key] = np.array([v if v is not None else [np.nan] * width for v in vals], dtype=np.float64)
        else:
            out[key] = np.array([json.dumps(v) for v in vals])  # nested records (metrics) as JSON text
    out["provenance"] = np.array(json.dumps(run.get("provenance", {})))
    return out


def episodes_to_npz(run: str | dict, path: str) -> None:
    """Writes ``episodes(run)`` to ``path`` (``.npz``), atomically."""
    cols = episodes(run)

    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **cols)

    _atomic(path, write)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m c2f.export", description="Export dataset D or E of a scene.")
    p.add_argument("name", help="task or reaching object (c2f.names())")
    p.add_argument("--kind", default="d", choices=["d", "e"])
    p.add_argument("--format", default="npz", choices=["npz", "hdf5"])
    p.add_argument("--out", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cache")
    p.add_argument("--config")
    p.add_argument("--trajectories", type=int)
    a = p.parse_args(argv)
    try:
        data = load(a.name, a.kind, seed=a.seed, cache=a.cache, config=a.config, trajectories=a.trajectories)
        (to_npz if a.format == "npz" else to_hdf5)(data, a.out)
    except (ValueError, RuntimeError, OSError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"wrote {a.out}: {len(data['trajectory'])} samples of {a.name} {a.kind.upper()}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
