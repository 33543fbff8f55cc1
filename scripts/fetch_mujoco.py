#!/usr/bin/env python3
"""Fetch MuJoCo 3.17.0 (the version mujoco-rs 7.0.0 is built for) from the official PyPI wheel.

Unpacks libmujoco.so.3.17.0 and the C headers into third_party/mujoco/ (git-ignored), checks the
library's sha256, and writes lib/pkgconfig/mujoco.pc. Called by scripts/pkg-config-shim during
`cargo build`; safe to run by hand. Offline: set MUJOCO_WHEEL=/path/to/mujoco-3.17.0-...whl.
Concurrent calls are serialised with a lock directory.
"""
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile

VERSION = "3.17.0"
SO_NAME = f"libmujoco.so.{VERSION}"
SO_SHA256 = "23496b023ee80fb61ab71167e94bc649f9941710fde96b18bb8204fb332523ad"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEST = os.environ.get("MUJOCO_LOCAL_DIR", os.path.join(ROOT, "third_party", "mujoco"))
HELP = (
    "How to fix: make sure `python3 -m pip` works and PyPI is reachable, or download the wheel\n"
    f"  mujoco=={VERSION} for manylinux_2_28_x86_64 yourself and point MUJOCO_WHEEL at it:\n"
    "    MUJOCO_WHEEL=/path/to/mujoco-3.17.0-cp311-cp311-manylinux_2_28_x86_64.whl cargo build --release\n"
    "  or install MuJoCo 3.17.0 yourself and set MUJOCO_DYNAMIC_LINK_DIR=/abs/path/to/mujoco/lib."
)


def fail(what: str) -> "None":
    sys.stderr.write(f"\nerror: could not fetch MuJoCo {VERSION}: {what}\n{HELP}\n")
    sys.exit(1)


def sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def installed() -> bool:
    so = os.path.join(DEST, "lib", SO_NAME)
    pc = os.path.join(DEST, "lib", "pkgconfig", "mujoco.pc")
    hdr = os.path.join(DEST, "include", "mujoco", "mujoco.h")
    return all(os.path.isfile(p) for p in (so, pc, hdr)) and sha256(so) == SO_SHA256


def download(tmp: str) -> str:
    wheel = os.environ.get("MUJOCO_WHEEL")
    if wheel:
        if not os.path.isfile(wheel):
            fail(f"MUJOCO_WHEEL={wheel} is not a file")
        return wheel
    cmd = [sys.executable, "-m", "pip", "download", "--no-deps", "--only-binary=:all:",
           "--platform", "manylinux_2_28_x86_64", "--python-version", "3.11",
           "--implementation", "cp", "--abi", "cp311", "-d", tmp, f"mujoco=={VERSION}",
           "--disable-pip-version-check", "-q"]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except FileNotFoundError:
        fail(f"{sys.executable} not found")
    except subprocess.TimeoutExpired:
        fail("pip download timed out after 600 s (no network?)")
    if r.returncode != 0:
        fail(f"`{' '.join(cmd)}` failed:\n{r.stderr.strip()[-2000:]}")
    wheels = [f for f in os.listdir(tmp) if f.endswith(".whl")]
    if not wheels:
        fail("pip reported success but left no wheel")
    return os.path.join(tmp, wheels[0])


def unpack(wheel: str, stage: str) -> None:
    try:
        z = zipfile.ZipFile(wheel)
    except zipfile.BadZipFile as e:
        fail(f"{wheel} is not a valid wheel ({e})")
    names = z.namelist()
    so = [n for n in names if n.endswith("/" + SO_NAME)]
    if not so:
        fail(f"{wheel} holds no {SO_NAME} (wrong version or platform?)")
    os.makedirs(os.path.join(stage, "lib", "pkgconfig"))
    with z.open(so[0]) as src, open(os.path.join(stage, "lib", SO_NAME), "wb") as dst:
        shutil.copyfileobj(src, dst)
    got = sha256(os.path.join(stage, "lib", SO_NAME))
    if got != SO_SHA256:
        fail(f"{SO_NAME} from {wheel} has sha256 {got}, expected {SO_SHA256}")
    for n in names:
        marker = "mujoco/include/mujoco/"
        if marker in n and not n.endswith("/"):
            rel = n[n.index(marker) + len("mujoco/include/"):]
            out = os.path.join(stage, "include", rel)
            os.makedirs(os.path.dirname(out), exist_ok=True)
            with z.open(n) as src, open(out, "wb") as dst:
                shutil.copyfileobj(src, dst)
    if not os.path.isfile(os.path.join(stage, "include", "mujoco", "mujoco.h")):
        fail(f"{wheel} holds no include/mujoco/mujoco.h")
    os.symlink(SO_NAME, os.path.join(stage, "lib", "libmujoco.so"))
    pc = (f"prefix={DEST}\nlibdir=${{prefix}}/lib\nincludedir=${{prefix}}/include\n\n"
          f"Name: mujoco\nDescription: MuJoCo physics (from the PyPI wheel)\nVersion: {VERSION}\n"
          "Libs: -L${libdir} -lmujoco\nCflags: -I${includedir}\n")
    with open(os.path.join(stage, "lib", "pkgconfig", "mujoco.pc"), "w") as f:
        f.write(pc)


def main() -> None:
    if installed():
        return
    parent = os.path.dirname(DEST)
    os.makedirs(parent, exist_ok=True)
    lock = DEST + ".lock"
    deadline = time.time() + 900
    while True:
        try:
            os.mkdir(lock)
            break
        except FileExistsError:
            if time.time() > deadline:
                fail(f"lock {lock} held for 15 minutes; remove it if no build is running")
            time.sleep(0.5)
    try:
        if installed():
            return
        sys.stderr.write(f"fetching MuJoCo {VERSION} from PyPI into {DEST} ...\n")
        with tempfile.TemporaryDirectory(dir=parent) as tmp:
            wheel = download(tmp)
            stage = os.path.join(tmp, "stage")
            unpack(wheel, stage)
            if os.path.exists(DEST):
                shutil.rmtree(DEST)
            os.rename(stage, DEST)
    finally:
        os.rmdir(lock)


if __name__ == "__main__":
    main()
