"""The 8 directions of the directional tasks, k · 45° for k = 0 … 7, as float32 unit vectors (x, y)."""

import math

import numpy as np

DIRECTIONS = np.array([[math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)] for k in range(8)], np.float32)
DIRECTIONS.flags.writeable = False
