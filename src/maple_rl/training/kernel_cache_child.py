"""The child process of `kernel_cache.fill_kernel_cache`: train the tiny config it was given, then exit."""

from __future__ import annotations

import sys

from maple_rl.training.config import config_from_file
from maple_rl.training.trainer import train

if __name__ == "__main__":
    train(config_from_file(sys.argv[1]), out=sys.argv[2])
