"""The paper's benches from Python, with your own estimators scored beside the paper's methods.

An estimator is any object with::

    name = "My estimator"          # its table row (default: the class name)
    uses_f = True                  # receive f's per-image prediction (default True)
    def reset(self): ...           # start of an episode
    def update(self, image, tcp_pose, prediction):
        # image: (64, 64, 3) uint8 wrist image; tcp_pose: (x, y, z, yaw) as the robot believes
        # it; prediction: f's robot-frame bottleneck (x, y, yaw) for this image, or None when
        # uses_f is False (bring your own network).
        return (x, y, yaw)         # or ((x, y, yaw), (sigma_x, sigma_y, sigma_yaw))

Every episode gets a fresh copy (``copy.deepcopy`` of the object you pass, or a call of the
class you pass), so estimators keep their state in ``self`` freely. Its episodes are cached
under a key that holds its source file and its pickled state, so editing it reruns its own
episodes and nothing else.

``reaching(...)`` and ``imitation(...)`` run ``c2f bench reaching|imitation`` in this process and
return the run's JSON as a dict (its report is written to ``out`` as by the command line).
"""

from __future__ import annotations

import copy
import hashlib
import inspect
import json
import os
import pickle
import re
import sys
from typing import Any, Iterable

from . import _native
from ._native import to_robot

__all__ = ["reaching", "imitation", "register", "to_robot", "main"]


def _slug(name: str) -> str:
    s = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")
    return "py-" + (s or "estimator")


def _source_hash(obj: Any) -> str:
    cls = obj if inspect.isclass(obj) else type(obj)
    h = hashlib.sha256()
    h.update(f"{cls.__module__}.{cls.__qualname__}".encode())
    try:
        src = inspect.getsourcefile(cls)
        if src and os.path.isfile(src):
            with open(src, "rb") as f:
                h.update(f.read())
    except (TypeError, OSError):
        h.update(b"<no source>")
    return h.hexdigest()


def _state_hash(obj: Any) -> str:
    if inspect.isclass(obj):
        return "class"
    try:
        return hashlib.sha256(pickle.dumps(obj, protocol=4)).hexdigest()
    except Exception:  # noqa: BLE001 - unpicklable state: its repr is the best key there is
        return hashlib.sha256(repr(vars(obj) if hasattr(obj, "__dict__") else obj).encode()).hexdigest()


def register(estimator: Any, name: str | None = None) -> str:
    """Registers a Python estimator (an object or a class) as a bench method; returns its slug
    (``py-…``), which ``methods=`` and ``--methods`` accept."""
    cls = estimator if inspect.isclass(estimator) else type(estimator)
    for attr in ("reset", "update"):
        if not callable(getattr(cls, attr, None)):
            raise TypeError(f"estimator {cls.__qualname__} has no {attr}() method (see help(c2f.bench))")
    label = name or getattr(estimator, "name", None) or cls.__name__
    if not isinstance(label, str):
        raise TypeError(f"estimator {cls.__qualname__}: name must be a string, got {label!r}")
    uses_f = bool(getattr(estimator, "uses_f", True))
    sigma = getattr(estimator, "sigma_source", None)
    key = getattr(estimator, "cache_key", None)
    fingerprint = hashlib.sha256(
        f"{_source_hash(estimator)}|{_state_hash(estimator)}|{key}|{uses_f}|{sigma}".encode()
    ).hexdigest()
    if inspect.isclass(estimator):
        factory = estimator
    else:
        proto = copy.deepcopy(estimator)

        def factory(proto=proto):
            return copy.deepcopy(proto)

    return _native.register_estimator(_slug(label), label, factory, fingerprint, uses_f=uses_f, sigma=sigma)


def _method_args(methods: Iterable[Any] | None, rows_with_correction: bool = False) -> list[str]:
    if methods is None:
        return []
    names = []
    for m in methods:
        if isinstance(m, str):
            names.append(m)
        else:
            slug = register(m)
            # Table II: a method's two rows, without and with g's last-inch correction.
            names += [slug, slug + "-corr"] if rows_with_correction else [slug]
    return ["--methods", ",".join(names)]


def _run(kind: str, methods, out: str, extra: list[str]) -> dict[str, Any]:
    args = ["bench", kind, "--out", str(out)] + _method_args(methods, kind == "imitation") + extra
    status = _native.run_cli(args, "c2f " + " ".join(args) + f" (from Python: c2f.bench.{kind})")
    if status != 0:
        raise RuntimeError(f"c2f bench {kind} failed (exit status {status}); its message is above")
    stem = _stem(kind, extra)
    with open(os.path.join(out, stem + ".json")) as f:
        return json.load(f)


def _stem(kind: str, extra: list[str]) -> str:
    stem = kind
    if "--thorough" in extra:
        stem += "-thorough"
    if "--pose-range" in extra and extra[extra.index("--pose-range") + 1] in ("centre", "center", "full"):
        stem += "-centre"
    return stem


def _flags(**kw) -> list[str]:
    out = []
    for k, v in kw.items():
        if v is None or v is False:
            continue
        flag = "--" + k.replace("_", "-")
        if v is True:
            out.append(flag)
        elif isinstance(v, (list, tuple)):
            out += [flag, ",".join(str(x) for x in v)]
        else:
            out += [flag, str(v)]
    return out


#: Options both benches take, as keyword arguments (the command line's flags, ``_`` for ``-``).
OPTIONS = ("poses", "seed", "seeds", "quick", "thorough", "pose_range", "cache", "config", "trajectories")


def _options(kind: str, options: dict[str, Any]) -> list[str]:
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise TypeError(f"c2f.bench.{kind}: unknown option(s) {', '.join(unknown)} (known: {', '.join(OPTIONS)})")
    return _flags(**options)


def reaching(methods=None, *, objects=None, out="results", **options) -> dict[str, Any]:
    """Table I (``c2f bench reaching``) with ``methods`` (slugs, names or Python estimators; default:
    every registered method) on ``objects`` (default: the seven). ``options``: ``OPTIONS``, as the
    command line's flags (``quick=True``, ``seeds=3``, ``pose_range="centre"``, ``cache="dir"``…).
    Returns the run's JSON; the report is written to ``out``."""
    return _run("reaching", methods, out, _flags(objects=objects) + _options("reaching", options))


def imitation(methods=None, *, tasks=None, out="results", **options) -> dict[str, Any]:
    """Table II (``c2f bench imitation``): ``methods`` are rows such as ``"vs"``, ``"filtering-corr"``,
    or a Python estimator (which adds its two rows, with and without g's correction); ``tasks``
    default to the eight; ``options`` as for ``reaching``."""
    return _run("imitation", methods, out, _flags(tasks=tasks) + _options("imitation", options))


def main(argv: list[str] | None = None) -> int:
    """``python -m c2f ARGS``: the ``c2f`` command line, where ``--methods`` may name Python
    estimators as ``py:module:attr`` (attr: an estimator object or class)."""
    import importlib

    args = list(sys.argv[1:] if argv is None else argv)
    for i, a in enumerate(args):
        if a == "--methods" and i + 1 < len(args):
            resolved = []
            for m in args[i + 1].split(","):
                if m.startswith("py:"):
                    parts = m.split(":")
                    if len(parts) != 3:
                        print(f"error: {m}: a Python estimator is py:MODULE:ATTR", file=sys.stderr)
                        return 1
                    try:
                        mod = importlib.import_module(parts[1])
                        obj = getattr(mod, parts[2])
                    except (ImportError, AttributeError) as e:
                        print(f"error: {m}: cannot import it ({e}); is its module on PYTHONPATH?", file=sys.stderr)
                        return 1
                    try:
                        m = register(obj)
                    except (TypeError, ValueError) as e:
                        print(f"error: {m}: {e}", file=sys.stderr)
                        return 1
                resolved.append(m)
            args[i + 1] = ",".join(resolved)
    return _native.run_cli(args, "python -m c2f " + " ".join(sys.argv[1:] if argv is None else argv))
