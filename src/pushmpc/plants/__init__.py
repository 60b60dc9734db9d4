"""Plants: the quasi-static pushing model and the MuJoCo physics simulation."""

from pushmpc.plants.base import Measurement, Plant, make_plant

__all__ = ["Measurement", "Plant", "make_plant"]
