"""Estimators a user might write, numpy only (importable as ``py:estimators:ATTR``)."""

import numpy as np

import c2f


class RunningMedian:
    """The per-axis median of f's last k predictions (yaw on the circle)."""

    name = "Running median"
    uses_f = True

    def __init__(self, k=5):
        self.k = k
        self.buf = []

    def reset(self):
        self.buf = []

    def update(self, image, tcp_pose, prediction):
        self.buf = (self.buf + [np.asarray(prediction)])[-self.k :]
        a = np.array(self.buf)
        yaw = np.arctan2(np.median(np.sin(a[:, 2])), np.median(np.cos(a[:, 2])))
        return float(np.median(a[:, 0])), float(np.median(a[:, 1])), float(yaw)


class NearestInD:
    """Brings its own 'network': the label of the nearest image of an exported D (16 × 16 grey)."""

    name = "Nearest image in D"
    uses_f = False

    def __init__(self, data):
        self.keys = self._key(data["images"])
        self.labels = data["labels"][:, :3]

    @staticmethod
    def _key(images):
        g = images.reshape(-1, 16, 4, 16, 4, images.shape[-1]).mean(axis=(2, 4, 5))
        return g.reshape(len(images), -1).astype(np.float32)

    def reset(self):
        pass

    def update(self, image, tcp_pose, prediction):
        k = self._key(image[None])[0]
        i = int(np.argmin(((self.keys - k) ** 2).sum(axis=1)))
        return c2f.bench.to_robot(tuple(tcp_pose), tuple(self.labels[i]))


class Raises(RunningMedian):
    name = "Raiser"

    def update(self, image, tcp_pose, prediction):
        raise ValueError("my network is not trained yet")


class ReturnsNaN(RunningMedian):
    name = "NaN maker"

    def update(self, image, tcp_pose, prediction):
        return (float("nan"), 0.0, 0.0)


class WrongShape(RunningMedian):
    name = "Two numbers"

    def update(self, image, tcp_pose, prediction):
        return (0.5, 0.0)


running_median = RunningMedian()
