"""c2f: Coarse-to-Fine Imitation Learning (Johns, ICRA 2021) reproduced in MuJoCo, from Python.

- ``c2f.envs``: the eight tasks and seven reaching objects as Gymnasium environments, registered
  as ``c2f/Knife-v0``, ``c2f/Mug-v0`` and so on (``gymnasium.make("c2f/Knife-v0")``).
- ``c2f.bench``: the paper's two benches, with your own estimator scored beside the paper's
  methods (``c2f.bench.reaching(methods=["visual-servoing", MyEstimator()])``).
- ``c2f.export``: datasets D and E as ``.npz`` or robomimic-style HDF5.
- ``python -m c2f ARGS``: the ``c2f`` command line in this process (``--methods py:module:attr``).
"""

from . import _native
from ._native import names

__version__ = _native.__version__

from . import envs  # noqa: E402  (registers the environments with Gymnasium)
from . import bench  # noqa: E402
from . import export  # noqa: E402

__all__ = ["envs", "bench", "export", "names", "__version__"]
