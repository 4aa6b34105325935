"""krocktrav: learning where the legged robot Krock can walk, from simulations."""

__version__ = "0.1.0"
